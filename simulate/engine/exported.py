r"""Traced programs kept on disk (:mod:`jax.export`), so a new process skips tracing.

JAX's persistent cache (:mod:`simulate.engine.jaxconfig`) stores *compiled*
programs, but it is asked only after the Python function has been traced and
lowered, which for a diffrax solve costs 1-2 s in every new process.  This
module keeps the *lowered* program too: the first process to compile a
configuration serialises it (:func:`jax.export.export`, StableHLO), and later
processes deserialise it in milliseconds and hand it straight to XLA, whose
own cache then supplies the machine code.

The program is stored under a key that changes with anything that could
change it:

* the function's name and its static arguments (functions by their qualified
  name);
* the pytree structure of the arguments, which holds every static field of the
  engine's dataclasses (grid size and kind, effects, coupling, the laws), and
  each leaf's shape and dtype;
* the source of the packages ``simulate`` and ``stability`` (the terms are
  generated from the sympy model at import), and the versions of jax, jaxlib,
  diffrax and equinox.

So any edit of the code makes a new key; nothing is ever reused across code
versions.  Anything that goes wrong while exporting or loading (a program that
cannot be serialised, a damaged file, ``flatbuffers`` missing) falls back to the
ordinary traced call: the store is only ever a shortcut.  It lives beside the
XLA cache in ``$ACTIVE_TUBE_CACHE/exported`` and is off with it
(``ACTIVE_TUBE_XLA_CACHE=off``).
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import os
import pickle
import sys
import time
from collections.abc import Callable, Mapping
from contextlib import contextmanager
from functools import cache
from pathlib import Path

import numpy as np

from simulate import filelock
from simulate.engine.jaxconfig import cache_dir, jax

__all__ = ["compiled", "store_dir"]

_PACKAGES = ("simulate", "stability")
_VERSIONED = ("jax", "jaxlib", "diffrax", "equinox")
#: The programs this process has compiled, by their file and compile options.
_PROGRAMS: dict[tuple[Path, tuple], tuple] = {}


def store_dir() -> Path | None:
    """Where exported programs are kept, or ``None`` when the caches are off."""
    xla = cache_dir()
    return None if xla is None else xla.parent / "exported"


@cache
def _code_fingerprint() -> str:
    """A hash of the sources of ``simulate`` and ``stability`` and the library versions."""
    digest = hashlib.sha256()
    root = Path(__file__).resolve().parents[2]
    for package in _PACKAGES:
        for path in sorted((root / package).rglob("*.py")):
            digest.update(str(path.relative_to(root)).encode())
            digest.update(path.read_bytes())
    for name in _VERSIONED:
        try:
            digest.update(f"{name}={importlib.metadata.version(name)}".encode())
        except importlib.metadata.PackageNotFoundError:
            digest.update(f"{name}=?".encode())
    return digest.hexdigest()


def _describe(value) -> str:
    if callable(value):
        return f"{getattr(value, '__module__', '?')}.{getattr(value, '__qualname__', repr(value))}"
    return repr(value)


def _module_level(value) -> bool:
    """Whether ``value`` is a function its module and qualified name find again: only
    those are named safely in a key (two lambdas, or closures over different
    values, can share a qualified name)."""
    module = sys.modules.get(getattr(value, "__module__", None) or "")
    qualname = getattr(value, "__qualname__", "")
    if module is None or "<" in qualname:
        return False
    found = module
    for part in qualname.split("."):
        found = getattr(found, part, None)
    return found is value


def _exportable(fn, static: dict) -> bool:
    return all(_module_level(v) for v in (fn, *static.values()) if callable(v))


def _key(name: str, leaves: list[np.ndarray], treedef, static: dict) -> str:
    digest = hashlib.sha256(_code_fingerprint().encode())
    digest.update(name.encode())
    for k in sorted(static):
        digest.update(f"{k}={_describe(static[k])}".encode())
    digest.update(str(treedef).encode())
    for leaf in leaves:
        digest.update(f"{leaf.shape}{leaf.dtype}".encode())
    return digest.hexdigest()[:32]


def _leaves(args) -> tuple[list[np.ndarray], object]:
    # numpy leaves: strongly typed, so the exported signature and a later call agree
    leaves, treedef = jax.tree_util.tree_flatten(args)
    return [np.asarray(leaf) for leaf in leaves], treedef


def _flat(fn: Callable, treedef, static: dict):
    """``fn`` as a function of the argument leaves returning its output leaves, and a
    cell that receives the output's tree structure when it is traced."""
    out_tree = []

    def flat(*leaves):
        out = fn(*jax.tree_util.tree_unflatten(treedef, leaves), **static)
        out_leaves, tree = jax.tree_util.tree_flatten(out)
        out_tree[:] = [tree]
        return out_leaves

    return flat, out_tree


def _load(path: Path):
    with path.open("rb") as fh:
        out_tree, blob = pickle.load(fh)
    return jax.export.deserialize(blob), out_tree


def _export(fn, leaves, treedef, static):
    """``fn`` traced and exported: ``(exported, out_tree)``."""
    flat, out_tree = _flat(fn, treedef, static)
    specs = [jax.ShapeDtypeStruct(leaf.shape, leaf.dtype) for leaf in leaves]
    exp = jax.export.export(jax.jit(flat))(*specs)
    return exp, out_tree[0]


def _store(path: Path, exp, out_tree) -> None:
    """Write ``exp`` to ``path``, atomically: a concurrent reader sees all or nothing."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        with tmp.open("wb") as fh:
            pickle.dump((out_tree, exp.serialize()), fh)
        os.replace(tmp, path)
    except OSError:  # an unwritable store is no store
        pass


#: How long a process waits for another that is making the same program, before
#: it makes the program itself (the other may hang; a dead one frees the lock).
MAKING_TIMEOUT_S = 120.0


@contextmanager
def _making(path: Path):
    """Make ``path``'s program alone: a second process asking for a program that is
    not on disk yet waits while the first exports and compiles it, then loads the
    file and XLA's cached machine code, instead of compiling it too.

    Two pool workers start an ensemble's first batches together, and two pytest
    workers often ask for one program: each compiled it at the same time on a
    core of its own, where one compile has both cores (XLA compiles on two
    threads: 2.7 s on two cores, 4.0 s on one).  A program already on disk is
    not locked; without ``fcntl`` (not POSIX) or a writable store, nothing is.
    """
    if not filelock.available() or path.exists():
        yield
        return
    try:
        locks = path.parent.parent / "locks"  # beside the store, not in it
        locks.mkdir(parents=True, exist_ok=True)
        handle = (locks / f"{path.stem}.lock").open("a")
    except OSError:
        yield
        return
    with handle:
        filelock.lock_by(handle, time.monotonic() + MAKING_TIMEOUT_S)  # or go on without
        yield  # the lock goes with the file


def _compile(lowered, options: Mapping[str, object] | None):
    """``lowered`` compiled with XLA's ``options``, or without those this XLA does not
    know (it names each in an ``INVALID_ARGUMENT`` error: options come and go
    between versions)."""
    options = dict(options or {})
    while True:
        try:
            return lowered.compile(options or None)
        except jax.errors.JaxRuntimeError as exc:
            unknown = [k for k in options if f"No such compile option: '{k}'" in str(exc)]
            if not unknown:
                raise
            for k in unknown:
                del options[k]


def compiled(
    fn: Callable,
    args: tuple,
    static: dict,
    *,
    name: str,
    options: Mapping[str, object] | None = None,
) -> tuple[Callable, float]:
    """``(call, seconds)``: ``fn(*args, **static)`` compiled, and the time it took.

    ``call(*args)`` takes arguments of the same structure, shapes and dtypes as
    ``args`` and returns what ``fn`` returns.  The program comes from the disk
    when an earlier process exported it under the same key, else ``fn`` is
    traced, exported and stored; without a store (or if exporting fails) it is
    ``jax.jit(fn)`` lowered and compiled as usual.  ``name`` names the program
    in the key (with ``fn``'s qualified name); ``options`` are XLA's compile
    options (``Lowered.compile``), dropped where this XLA does not know them.
    """
    start = time.perf_counter()
    leaves, treedef = _leaves(args)
    root = store_dir()
    call = None
    if root is not None and _exportable(fn, static):
        path = root / f"{name}-{_key(name + _describe(fn), leaves, treedef, static)}.jaxexport"
        # the exported program does not depend on the options, its machine code does
        mine = (path, tuple(sorted((options or {}).items())))
        try:
            if mine not in _PROGRAMS:  # this process's programs, then the disk's
                with _making(path):
                    new = not path.exists()
                    exp, out_tree = _export(fn, leaves, treedef, static) if new else _load(path)
                    lowered = jax.jit(exp.call).lower(*leaves)
                    _PROGRAMS[mine] = (_compile(lowered, options), out_tree)
                    if new:
                        # Only now, with the machine code in XLA's cache: a process
                        # that finds the file takes no lock and would compile the
                        # program again if it came while this one was compiling.
                        _store(path, exp, out_tree)
            program, out_tree = _PROGRAMS[mine]

            def call(*call_args):
                flat, _ = _leaves(call_args)
                return jax.tree_util.tree_unflatten(out_tree, program(*flat))

        except Exception:  # noqa: BLE001 -- any failure: the ordinary traced path
            call = None
    if call is None:
        jitted = fn if hasattr(fn, "lower") else jax.jit(fn, static_argnames=tuple(static))
        call = _compile(jitted.lower(*args, **static), options)
    return call, time.perf_counter() - start
