"""Plan-parser accuracy on the labelled plan corpora, per style, with and without the semantic fallback.

    python benchmarks/parser_corpus.py [--corpus tests/data/plan_corpus.yaml]
                                       [--heldout tests/data/plan_heldout.yaml] [--errors] [--json OUT]

Columns: `rules` is parse_plan alone; `+fallback` adds the MiniLM nearest-prototype fallback for texts the
rules do not read (the default `covlm vlm parse` runs); `+conflicts` also lets it decide conflicting
instructions (decide_conflicts=True, an ablation: off by default); `fb` counts the texts the fallback
decided. The held-out file was written after the rules were tuned and never used to tune them.
"""

from __future__ import annotations

import argparse
import json
import time
from collections import defaultdict
from pathlib import Path

import yaml

from covlm_mj.vlm.parser import parse_plan
from covlm_mj.vlm.plan_semantics import SemanticFallback

ROOT = Path(__file__).resolve().parents[1]
COLUMNS = ("rules", "+fallback", "+conflicts")


def load(path: Path) -> list[dict[str, str]]:
    """The corpus entries ({text, label, style})."""
    return yaml.safe_load(path.read_text(encoding="utf-8"))


def score(entries: list[dict[str, str]], fallbacks: dict[str, SemanticFallback | None]) -> dict[str, dict]:
    """Per style and overall: n, correct per column, texts the fallback decided, and the misses."""
    table: dict[str, dict] = defaultdict(lambda: {"n": 0, "fb": 0, **{c: 0 for c in COLUMNS}})
    misses: list[str] = []
    for e in entries:
        for row in (table[e["style"]], table["overall"]):
            row["n"] += 1
        for column, fb in fallbacks.items():
            r = parse_plan(e["text"], fb)
            ok = r.meta_action.name == e["label"]
            for row in (table[e["style"]], table["overall"]):
                row[column] += ok
                row["fb"] += column == "+fallback" and r.rule == "semantic_fallback"
            if column == "+fallback" and not ok:
                got = f"{r.meta_action.name} ({r.rule})"
                misses.append(f"[{e['style']}] want {e['label']}, got {got}: {e['text']!r}")
    return {"styles": dict(table), "misses": misses}


def print_table(title: str, result: dict) -> None:
    """One line per style: n, accuracy per column, fallback decisions."""
    print(f"\n{title}")
    print(f"{'style':18} {'n':>4} " + " ".join(f"{c:>11}" for c in COLUMNS) + f" {'fb':>4}")
    styles = result["styles"]
    for style in sorted(s for s in styles if s != "overall") + ["overall"]:
        row = styles[style]
        cells = " ".join(f"{row[c] / row['n']:>6.3f} {row[c]:>4}" for c in COLUMNS)
        print(f"{style:18} {row['n']:>4} {cells} {row['fb']:>4}")


def main() -> None:
    formatter = argparse.RawDescriptionHelpFormatter
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=formatter)
    parser.add_argument("--corpus", type=Path, default=ROOT / "tests/data/plan_corpus.yaml")
    parser.add_argument("--heldout", type=Path, default=ROOT / "tests/data/plan_heldout.yaml")
    parser.add_argument("--errors", action="store_true", help="List the texts missed with the fallback.")
    parser.add_argument("--json", type=Path, help="Also write the tables as JSON here.")
    args = parser.parse_args()

    fallback, conflicts = SemanticFallback(threads=1), SemanticFallback(threads=1, decide_conflicts=True)
    start = time.perf_counter()
    if not fallback.available or not conflicts.available:
        raise SystemExit(f"semantic fallback unavailable: {fallback.error}")
    print(f"MiniLM fallback loaded in {time.perf_counter() - start:.1f} s (1 torch thread)")
    fallbacks = {"rules": None, "+fallback": fallback, "+conflicts": conflicts}
    out = {}
    for name, path in (("corpus", args.corpus), ("held-out", args.heldout)):
        if not path.is_file():
            continue
        entries = load(path)
        start = time.perf_counter()
        out[name] = score(entries, fallbacks)
        seconds = time.perf_counter() - start
        print_table(f"{name}: {path.relative_to(ROOT) if path.is_relative_to(ROOT) else path} "
                    f"({len(entries)} texts, {seconds:.1f} s for all columns)", out[name])  # fmt: skip
        if args.errors:
            print("\n".join("  " + m for m in out[name]["misses"]) or "  (no misses)")
    texts = [e["text"] for e in load(args.corpus)]
    start = time.perf_counter()
    for t in texts:
        parse_plan(t)
    print(f"\nrules alone: {len(texts) / (time.perf_counter() - start):.0f} plans/s")
    if args.json:
        args.json.write_text(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
