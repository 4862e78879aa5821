"""`covlm cache`: what covlm_mj keeps on disk between runs (the plan embedding store), and clearing it."""

from __future__ import annotations

from pathlib import Path

import typer

from covlm_mj.cli.common import console

cache_app = typer.Typer(help="The plan embedding store on disk ($COVLM_CACHE_DIR).", no_args_is_help=True)


def _cache_folder() -> Path | None:
    """The cache folder, or None (said on the console) when COVLM_CACHE_DIR=off."""
    from covlm_mj.vlm.embedding_store import cache_dir

    where = cache_dir()
    if where is None:
        console.print("no store: COVLM_CACHE_DIR=off", highlight=False)
    return where


@cache_app.command("info")
def info() -> None:
    """Where the store is, and each model's file with its plans and size."""
    from covlm_mj.vlm.embedding_store import describe_store, store_files

    where = _cache_folder()
    if where is None:
        return
    files = store_files(where)
    console.print(f"cache folder: {where} ({len(files)} store file(s))", highlight=False)
    for path in files:
        d = describe_store(path)
        plans = d["plans"] if d["plans"] is not None else f"unreadable ({d['error']})"
        console.print(f"  {path.name}: {plans} plans, {int(d['bytes']) / 1e6:.1f} MB", highlight=False)


@cache_app.command("clear")
def clear() -> None:
    """Delete the store files (runs then compute their plan embeddings again; results do not change)."""
    from covlm_mj.vlm.embedding_store import clear_stores

    where = _cache_folder()
    if where is not None:
        removed = clear_stores(where)
        console.print(f"deleted {len(removed)} store file(s) in {where}", highlight=False)
