"""Makes shared libraries look uninstalled to Python child processes, for tests of the missing-library path.

A ``sitecustomize`` put first on ``PYTHONPATH`` makes ``ctypes.util.find_library`` return None and
``ctypes.CDLL`` raise the loader's OSError for the hidden names: what PyOpenGL and covlm see on a machine
without the package, whether or not it is installed here.
"""

from __future__ import annotations

import os
from pathlib import Path

_SHIM = """
import ctypes, ctypes.util, os
_HIDDEN = {names!r}
_find, _init = ctypes.util.find_library, ctypes.CDLL.__init__

def _hidden(name):
    return name is not None and any(h in os.path.basename(str(name)) for h in _HIDDEN)

def _cdll_init(self, name, *args, **kwargs):
    if _hidden(name):
        raise OSError(f"{{name}}: cannot open shared object file: No such file or directory")
    _init(self, name, *args, **kwargs)

ctypes.util.find_library = lambda name: None if _hidden(name) else _find(name)
ctypes.CDLL.__init__ = _cdll_init
"""


def hiding_env(folder: Path, *names: str) -> dict[str, str]:
    """Environment additions under which child interpreters cannot find or load the libraries `names`
    (e.g. "OSMesa"); the shim is written into `folder`."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "sitecustomize.py").write_text(_SHIM.format(names=tuple(names)))
    rest = os.environ.get("PYTHONPATH")
    return {"PYTHONPATH": str(folder) + (os.pathsep + rest if rest else "")}
