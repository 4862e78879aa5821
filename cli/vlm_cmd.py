"""`covlm vlm`: the chain-of-thought VLM step: ask a backend, parse a plan."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from covlm_mj.cli.common import at_least, console, fail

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
    density: str | None = typer.Option(None, help="Traffic: empty, regular, dense."),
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
