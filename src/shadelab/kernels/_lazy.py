"""Numba dispatchers of a generated kernel module made on first use.

A kernel module defines 128 evaluation kernels (32 variants, two precisions, serial and threaded); making
their dispatchers when the module loads was 45 ms of its 50 ms (inspecting each function's signature,
setting up its disk cache), 0.9 s for the report gallery's 20 models, which use none of them: shading
takes the light passes (2026-12-22). The module's evaluation kernels are decorated with ``lazy(options)``
instead of ``njit(**options)``; ``__getattr__ = lazy.seal()`` at its end takes the undecorated functions
out of its namespace, and the first lookup of a kernel (``getattr(module, name)``) makes its dispatcher and
puts it there. The machine code is cached on disk as before (a dispatcher made later is the same
dispatcher of the same function)."""

from __future__ import annotations

import threading


class LazyKernels:
    """The evaluation kernels of one generated module (``namespace``: its globals)."""

    def __init__(self, namespace: dict):
        self._ns = namespace
        self._defs: dict = {}
        self._lock = threading.RLock()

    def __call__(self, options: dict, parallel: bool = False):
        """The decorator of a kernel compiled with the Numba ``options`` (and ``parallel=True``)."""

        def record(fn):
            self._defs[fn.__name__] = (fn, {**options, "parallel": True} if parallel else options)
            return fn

        return record

    def seal(self):
        """Take the recorded functions out of the namespace; returns the module's ``__getattr__``."""
        for name in self._defs:
            self._ns.pop(name, None)
        return self._getattr

    def _getattr(self, name: str):
        with self._lock:
            made = self._ns.get(name)
            if made is not None:
                return made
            if name not in self._defs:
                raise AttributeError(f"module {self._ns.get('__name__')!r} has no attribute {name!r}")
            # a threaded kernel calls the serial one, which Numba looks up in the module's globals
            if name.endswith("_par") and name[:-4] in self._defs:
                self._getattr(name[:-4])
            from numba import njit

            fn, options = self._defs[name]
            disp = njit(**options)(fn)
            hook = self._ns.get("_made_hook")
            if hook is not None:
                hook(name, disp)
            self._ns[name] = disp
            return disp
