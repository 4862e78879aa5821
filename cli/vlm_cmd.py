"""`covlm vlm`: the chain-of-thought VLM step: ask a backend, parse a plan."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from covlm_mj.cli.common import DENSITY_HELP, at_least, console, fail

vlm_app = typer.Typer(
    help="The chain-of-thought VLM step: ask a backend, parse a plan.", no_args_is_help=True
)


@vlm_app.command("parse")
def vlm_parse(
    text: str | None = typer.Argument(
        None, help="A plan text, e.g. 'Slow down for the pedestrian.', or - to read it from stdin."
    ),
    file: Path | None = typer.Option(None, "--file", "-f", help="Read the plan text from this file."),
    fallback: bool = typer.Option(
        True, "--fallback/--no-fallback", help="MiniLM nearest-prototype fallback if the rules read nothing."
    ),
) -> None:
    """Convert a plan text to a meta-action (the paper's Convert) and print it as JSON: the action, the rule
    that decided (tag, tag_value, instruction, drivelm, negation, keyword, semantic_fallback, none), how, and
    what the semantic fallback did (its similarity scores when it ran)."""
    import sys

    from covlm_mj.vlm.parser import parse_plan
    from covlm_mj.vlm.plan_semantics import default_fallback

    if (text is None) == (file is None):
        fail(ValueError("give the plan as TEXT, as - (stdin) or as --file PATH, exactly one of them"))
    if file is not None:
        try:
            text = file.read_text(encoding="utf-8", errors="replace")
        except OSError as err:
            fail(ValueError(f"cannot read plan file {file}: {err.strerror or err}"))
    elif text == "-":
        text = sys.stdin.read()
    r = parse_plan(text or "", default_fallback() if fallback else None)
    out = r.to_dict(full=True)
    if out["fallback"] is None:
        out["fallback"] = {"status": "not_needed" if fallback else "off"}
    print(json.dumps(out))


@vlm_app.command("ask")
def vlm_ask(
    town: str = typer.Option("seen", help="Town name, alias or path."),
    seed: int = typer.Option(0, help="Episode seed."),
    backend: str = typer.Option("seg", help="seg, oracle, hf or openai."),
    model: str | None = typer.Option(None, help="hf: hub id or local folder; openai: served model name."),
    base_url: str | None = typer.Option(None, help="openai: server URL, e.g. http://127.0.0.1:8000/v1."),
    step: int = typer.Option(0, callback=at_least(0), help="Drive this many steps (scripted) before asking."),
    density: str | None = typer.Option(None, help=DENSITY_HELP),
    png: Path = typer.Option(Path("panorama.png"), help="Where to save the panorama the VLM saw."),
) -> None:
    """Render the six views at one moment, save the panorama, print the three-turn dialogue."""
    import cv2

    from covlm_mj.evaluation.episodes import ask_once
    from covlm_mj.vlm.config import GuidanceConfig
    from covlm_mj.vlm.panorama import compose_panorama

    try:
        cfg = GuidanceConfig(backend=backend, model=model, base_url=base_url)
        dialogue, views = ask_once(town, seed, cfg, step, density)
    except ValueError as err:
        fail(err)
    png.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(png), compose_panorama(views, H=224)[..., ::-1])
    turns = ("Identification", "Prediction", "Planning")
    for i, (label, message) in enumerate(zip(turns, dialogue.messages[1::2], strict=False)):
        console.print(f"[bold]{label}[/bold] Q: {dialogue.messages[2 * i].content}", highlight=False)
        console.print(f"  A: {message.content}", highlight=False)
    flag = " (fallback: " + dialogue.error + ")" if dialogue.fallback else ""
    console.print(f"meta-action: {dialogue.meta_action.name}{flag}; panorama saved to {png}")


@vlm_app.command("dataset")
def vlm_dataset(
    out: Path = typer.Option(..., "--out", help="Dataset folder (created; a rerun resumes it)."),
    town: str = typer.Option("seen", help="Seen town (train/val/test by seed)."),
    episodes: int = typer.Option(20, callback=at_least(1), help="Episodes in the seen town."),
    unseen_town: str | None = typer.Option("unseen", help="Town of the 'unseen' split ('' for none)."),
    unseen_episodes: int | None = typer.Option(None, help="Episodes there (default: a fifth of --episodes)."),
    train_town: list[str] = typer.Option(
        [], "--train-town", help="A town whose every episode is training data (repeatable)."
    ),
    train_town_episodes: int | None = typer.Option(
        None, callback=at_least(1), help="Episodes in each --train-town (default: a fifth of --episodes)."
    ),
    density: str | None = typer.Option(None, help=DENSITY_HELP),
    scenario: str | None = typer.Option("all", help="A scenario name, 'all' (cycle them) or 'none'."),
    every: int = typer.Option(10, callback=at_least(1), help="A moment every N control steps."),
    seed: int = typer.Option(0, help="First episode seed."),
    policy: str = typer.Option(
        "expert",
        help="Driver: expert (privileged, traffic-aware), pure_pursuit (blind to traffic) or mix "
        "(every 4th episode pure pursuit, the rest expert).",
    ),
    max_steps: int = typer.Option(1000, callback=at_least(1), help="Steps per episode at most."),
    view_width: int = typer.Option(256, help="Width of each recorded view (height: half of it)."),
    reasoner: str = typer.Option(
        "v1",
        help="The oracle's rules for the labels: v1, v2 (turns, yielding), v3 (v2, plans with distance) "
        "or v4 (v3 in words the plan embedding tells apart).",
    ),
    lights: str | None = typer.Option(
        None,
        help="Traffic lights: auto (the town's, else by rule), town, rule, off, or mix (a town's even "
        "episodes auto, its odd ones off); default: the env's.",
    ),
) -> None:
    """Drive episodes and record every guidance moment: six class-id views (PNG), the context and the
    oracle's three-turn dialogue with its labels (JSONL); splits by seed plus the unseen town; data card."""
    import shlex
    import sys

    from covlm_mj.vlm_learning.dataset import DatasetConfig, record_dataset

    cfg = DatasetConfig(
        town=town, episodes=episodes, unseen_town=unseen_town or None, unseen_episodes=unseen_episodes,
        train_towns=tuple(train_town), train_town_episodes=train_town_episodes,
        density=density, scenario=None if scenario in (None, "none") else scenario, every=every, seed=seed,
        policy=policy, view_width=view_width, view_height=view_width // 2, max_steps=max_steps,
        reasoner=reasoner, lights=lights, command=shlex.join(["covlm", *sys.argv[1:]]),
    )  # fmt: skip
    try:
        summary = record_dataset(cfg, out)
    except (ValueError, KeyError, FileNotFoundError) as err:
        fail(err)
    console.print(json.dumps(summary))


@vlm_app.command("train")
def vlm_train(
    data: Path = typer.Option(..., "--data", help="A dataset folder from `covlm vlm dataset`."),
    out: Path = typer.Option(..., "--out", help="Model folder (loads with --backend hf --model OUT)."),
    base: str = typer.Option("tiny", help="tiny (from scratch) or an InternVL-hf Hub id / folder."),
    epochs: float = typer.Option(3.0, help="Passes over the train split."),
    lora: bool = typer.Option(False, "--lora", help="Fine-tune LoRA adapters (peft), merged on save."),
    batch_size: int = typer.Option(16, callback=at_least(1)),
    lr: float | None = typer.Option(None, help="Peak learning rate (default by base / LoRA)."),
    max_minutes: float | None = typer.Option(None, help="Stop after this long (with a checkpoint)."),
    max_samples: int | None = typer.Option(None, help="Use at most this many training moments."),
    threads: int | None = typer.Option(None, help="torch CPU threads."),
    resume: bool = typer.Option(False, "--resume", help="Continue from OUT's checkpoint."),
    balance: float = typer.Option(0.0, help="Oversample rare meta-actions: weight ~ count ** -BALANCE."),
    image_input: str = typer.Option(
        "rgb",
        help="tiny: rgb (palette panorama), classes (class fractions) or motion (class fractions of "
        "this moment and the one before).",
    ),
    patch: int = typer.Option(16, callback=at_least(1), help="tiny: vision patch size in px (tiles: 64 px)."),
    downsample: float = typer.Option(
        0.5, help="tiny: pixel-shuffle ratio; (64 / patch)^2 x downsample^2 visual tokens per tile."
    ),
    vision_width: int = typer.Option(
        64, callback=at_least(1), help="tiny: vision tower hidden size (heads: width / 32, MLP: 2 x width)."
    ),
    vision_layers: int = typer.Option(2, callback=at_least(1), help="tiny: vision tower layers."),
    vision_lr_scale: float = typer.Option(1.0, help="Vision tower + projector learning rate x this."),
    ident_steps: int = typer.Option(0, callback=at_least(0), help="First N steps: Identification loss only."),
    aux_weight: float = typer.Option(
        0.0,
        callback=at_least(0.0),
        help="Weight of training-only heads that read critical class and view off the image tokens.",
    ),
    aux_head: list[str] = typer.Option(
        ["class", "view"],
        help="A training-only head (repeat): class, view, meta_action or distance (log metres).",
    ),
    seed: int = typer.Option(0, help="Initialisation and sampling seed."),
    device: str = typer.Option("auto", help="auto (a CUDA GPU when torch sees one), cpu, cuda or cuda:N."),
) -> None:
    """Teacher-force the three CO-CoT answers of the oracle on the dataset; write a transformers model."""
    from covlm_mj.vlm_learning.model import IMAGE_INPUTS, TinyConfig, vision_tower
    from covlm_mj.vlm_learning.train import VLMTrainConfig, train

    if image_input not in IMAGE_INPUTS:
        fail(ValueError(f"--image-input must be one of {', '.join(IMAGE_INPUTS)}, not {image_input!r}"))
    try:  # a bad --aux-head, --patch, --downsample or --vision-width fails here, before any work
        tiny = TinyConfig(patch=patch, downsample=downsample, channels=IMAGE_INPUTS[image_input],
                          **vision_tower(vision_width, vision_layers))  # fmt: skip
        cfg = VLMTrainConfig(base=base, epochs=epochs, batch_size=batch_size, lr=lr, lora=lora,
                             balance=balance, max_minutes=max_minutes, max_samples=max_samples,
                             threads=threads, tiny=tiny, vision_lr_scale=vision_lr_scale,
                             ident_steps=ident_steps, aux_weight=aux_weight, aux_heads=tuple(aux_head),
                             seed=seed, device=device)  # fmt: skip
        summary = train(cfg, data, out, resume=resume)
    except (ValueError, FileNotFoundError, OSError) as err:
        fail(err)
    console.print(json.dumps(summary))


@vlm_app.command("evaluate")
def vlm_evaluate(
    model: str = typer.Option(..., "--model", help="seg, or an hf model folder / Hub id."),
    data: Path = typer.Option(..., "--data", help="A dataset folder."),
    split: str = typer.Option("test", help="train, val, test or unseen."),
    batch_size: int = typer.Option(16, callback=at_least(1)),
    threads: int = typer.Option(1, callback=at_least(1), help="CPU threads for the timed queries."),
    max_samples: int | None = typer.Option(None, help="Evaluate the first N moments only."),
    out: Path | None = typer.Option(None, help="Write report.json and report.md into this folder."),
) -> None:
    """Meta-action and critical-object accuracy against the oracle, view and distance errors, parse,
    fallback and disagreement rates, dialogues/s and model size, with 95 % CIs over episodes."""
    from covlm_mj.atomic import atomic_write
    from covlm_mj.vlm_learning.evaluate import EvalConfig, evaluate, report_markdown

    cfg = EvalConfig(split=split, batch_size=batch_size, threads=threads, max_samples=max_samples)
    try:
        report = evaluate(model, data, cfg)
    except (ValueError, FileNotFoundError, OSError) as err:
        fail(err)
    text = report_markdown(report)
    console.print(text, highlight=False)
    if out is not None:
        atomic_write(out / "report.json", lambda p: Path(p).write_text(json.dumps(report, indent=1)))
        atomic_write(out / "report.md", lambda p: Path(p).write_text(text))


@vlm_app.command("calibrate")
def vlm_calibrate(
    model: str = typer.Option(..., "--model", help="An hf model folder (constrained choice)."),
    data: Path = typer.Option(..., "--data", help="A validation dataset folder (never the test data)."),
    split: str = typer.Option("unseen", help="train, val, test or unseen."),
    label: str = typer.Option("SLOW", help="The label whose recall is matched to seg's."),
    batch_size: int = typer.Option(16, callback=at_least(1)),
    write: bool = typer.Option(False, "--write", help="Store the offset in the model folder."),
) -> None:
    """Logit adjustment: the smallest offset on LABEL's score at which the model recalls LABEL on the
    split as often as seg does; with --write, the model applies it from then on (covlm_choice.json)."""
    from covlm_mj.vlm_learning.calibrate import CalibrationConfig, calibrate, write_offset

    try:
        report = calibrate(model, data, CalibrationConfig(split=split, label=label, batch_size=batch_size))
        where = write_offset(model, report) if write else None
    except (ValueError, FileNotFoundError, OSError) as err:
        fail(err)
    console.print(json.dumps(report), highlight=False)
    if where is not None:
        console.print(f"wrote {where}", highlight=False)
