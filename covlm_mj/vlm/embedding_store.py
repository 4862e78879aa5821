"""Plan embeddings kept on disk, shared by every run and process of a machine: MiniLM costs ~20 ms per plan on
one CPU core, and reasoner v4's plans (distances, closing speeds) run to thousands per training run, most of
them the same from seed to seed. A sweep computes each plan once.

One SQLite file per model fingerprint (the model folder's bytes, torch's version, the CPU architecture), in
`$COVLM_CACHE_DIR` (default `$XDG_CACHE_HOME/covlm_mj`, i.e. `~/.cache/covlm_mj`); `COVLM_CACHE_DIR=off`
turns it off. A stored vector is bit-identical to a fresh one because the embedder computes each plan
alone or with plans of its own token length (no padding), so the store changes speed, never results.
A store that cannot be opened or written is logged once and counted, and the run goes on without it.
"""

from __future__ import annotations

import hashlib
import logging
import os
import platform
import sqlite3
import threading
from collections.abc import Sequence
from pathlib import Path

import numpy as np

log = logging.getLogger(__name__)
OFF = "off"
SCHEMA = "CREATE TABLE IF NOT EXISTS plans (text TEXT PRIMARY KEY, vector BLOB NOT NULL)"
_CHUNK = 500  # SQLite's default limit of bound parameters per statement is 999


def cache_dir() -> Path | None:
    """Where covlm_mj keeps its caches: `$COVLM_CACHE_DIR`, else `$XDG_CACHE_HOME/covlm_mj`; None when off."""
    value = os.environ.get("COVLM_CACHE_DIR", "").strip()
    if value.lower() == OFF:
        return None
    if value:
        return Path(value).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME", "").strip()
    return (Path(xdg).expanduser() if xdg else Path.home() / ".cache") / "covlm_mj"


def model_fingerprint(folder: Path) -> str:
    """16 hex digits over the model folder's files (names and bytes), torch's version and the CPU's kind."""
    import torch

    digest = hashlib.sha256(f"{torch.__version__}|{platform.machine()}".encode())
    for path in sorted(p for p in folder.rglob("*") if p.is_file()):
        digest.update(str(path.relative_to(folder)).encode())
        with path.open("rb") as f:
            for block in iter(lambda f=f: f.read(1 << 20), b""):
                digest.update(block)
    return digest.hexdigest()[:16]


class EmbeddingStore:
    """text -> float32 vector of one width in one SQLite file; safe across threads and processes."""

    def __init__(self, path: Path, dim: int):
        self.path = Path(path)
        self.dim = int(dim)
        self.hits = 0
        self.misses = 0
        self.failures = 0
        self._conn: sqlite3.Connection | None = None
        self._lock = threading.Lock()

    def get(self, texts: Sequence[str]) -> dict[str, np.ndarray]:
        """The stored vectors of those texts that are stored."""
        found: dict[str, np.ndarray] = {}
        unique = list(dict.fromkeys(texts))
        for s in range(0, len(unique), _CHUNK):
            chunk = unique[s : s + _CHUNK]
            rows = self._run(
                f"SELECT text, vector FROM plans WHERE text IN ({','.join('?' * len(chunk))})", chunk
            )
            for text, blob in rows or ():
                vector = np.frombuffer(blob, np.float32)
                if vector.size == self.dim:
                    found[text] = vector.copy()
        self.hits += len(found)
        self.misses += len(unique) - len(found)
        return found

    def put(self, rows: dict[str, np.ndarray]) -> None:
        """Store fresh vectors (a text already stored keeps its vector)."""
        if rows:
            items = [(t, np.ascontiguousarray(v, np.float32).tobytes()) for t, v in rows.items()]
            self._run("INSERT OR IGNORE INTO plans (text, vector) VALUES (?, ?)", items, many=True)

    def info(self) -> dict[str, object]:
        """For the run's record: the file, and this process's hits, misses and failures."""
        return {"path": str(self.path), "hits": self.hits, "misses": self.misses, "failures": self.failures}

    def close(self) -> None:
        with self._lock:
            if self._conn is not None:
                self._conn.close()
                self._conn = None

    def __getstate__(self) -> dict[str, object]:
        return {"path": self.path, "dim": self.dim}  # a new process opens its own connection

    def __setstate__(self, state: dict[str, object]) -> None:
        self.__init__(state["path"], state["dim"])  # type: ignore[misc, arg-type]

    def _run(self, sql: str, params: Sequence, many: bool = False) -> list | None:
        """One statement; an SQLite error disables the store (logged once, counted), never the run."""
        with self._lock:
            if self.failures:
                return None
            try:
                conn = self._connect()
                if many:
                    with conn:
                        conn.executemany(sql, params)
                    return None
                return conn.execute(sql, params).fetchall()
            except (sqlite3.Error, OSError) as err:
                self.failures += 1
                log.warning("plan embedding store %s disabled (%s: %s)", self.path, type(err).__name__, err)
                return None

    def _connect(self) -> sqlite3.Connection:
        if self._conn is None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            conn = sqlite3.connect(self.path, timeout=30.0, check_same_thread=False)
            conn.execute("PRAGMA journal_mode=WAL")
            conn.execute("PRAGMA synchronous=NORMAL")
            conn.execute(SCHEMA)
            conn.commit()
            self._conn = conn
        return self._conn


def open_store(folder: Path, model_name: str, dim: int, where: Path | None = None) -> EmbeddingStore | None:
    """The store for the model in `folder`, under `where` (default: `cache_dir()`); None when that is off."""
    where = where if where is not None else cache_dir()
    if where is None:
        return None
    name = f"{model_name}-{model_fingerprint(folder)}.sqlite"
    return EmbeddingStore(where / "plan-embeddings" / name, dim)


def store_files(where: Path | None = None) -> list[Path]:
    """The store files under `where` (default: `cache_dir()`), one per model; none when the cache is off."""
    where = where if where is not None else cache_dir()
    folder = where / "plan-embeddings" if where is not None else None
    return sorted(folder.glob("*.sqlite")) if folder is not None and folder.is_dir() else []


def describe_store(path: Path) -> dict[str, object]:
    """A store file's plans and bytes on disk (its write-ahead log included)."""
    size = sum(p.stat().st_size for p in path.parent.glob(path.name + "*") if p.is_file())
    try:
        with sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=5.0) as conn:
            plans = int(conn.execute("SELECT COUNT(*) FROM plans").fetchone()[0])
    except sqlite3.Error as err:
        return {"path": str(path), "plans": None, "bytes": size, "error": str(err)}
    return {"path": str(path), "plans": plans, "bytes": size}


def clear_stores(where: Path | None = None) -> list[Path]:
    """Delete every store file (and its write-ahead log) under `where`; returns the stores deleted. A run
    that still has one open goes on with its own copy and recomputes nothing it already holds in memory."""
    removed = []
    for path in store_files(where):
        for part in path.parent.glob(path.name + "*"):
            part.unlink(missing_ok=True)
        removed.append(path)
    return removed
