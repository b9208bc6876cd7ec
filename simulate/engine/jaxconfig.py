"""JAX set up once for the engine: float64, the persistent compilation cache, threads.

Importing this module imports JAX; every engine module imports JAX through it,
so the settings below hold before the first array is made.  ``stability`` never
imports it (its command must not pay for JAX).

* ``jax_enable_x64``: the model needs float64 (a linear mode of amplitude 1e-9
  lives in the ninth digit of the radius).
* ``EQX_ON_ERROR=nan``: equinox's run-time checks are host callbacks, which the
  persistent cache cannot store; with ``nan`` a failed check gives NaN, and the
  engine reports every failure from the solution's result codes instead.
  (Measured: with the default ``raise`` no diffrax solve was written to the
  cache, with ``throw=False`` alone neither.)
* The compilation cache lives in ``$ACTIVE_TUBE_CACHE/xla`` (default
  ``~/.cache/active-tube/xla``), so a second process compiling the same
  program loads it instead; ``ACTIVE_TUBE_XLA_CACHE=off`` switches it off.
* ``ACTIVE_TUBE_THREADS=1`` keeps XLA's Eigen ops to one thread
  (``--xla_cpu_multi_thread_eigen=false``), for processes that share the cores
  with others.  Off by default, also in pool workers: two workers without it
  ran an ensemble as fast as with it (the engine's programs are LAPACK, FFT and
  fused loops), and the flag is part of XLA's cache key, so a process with it
  cannot load the machine code one without it compiled.
"""

from __future__ import annotations

import os
from pathlib import Path

os.environ.setdefault("EQX_ON_ERROR", "nan")
if os.environ.get("ACTIVE_TUBE_THREADS") == "1":
    flags = os.environ.get("XLA_FLAGS", "")
    if "multi_thread_eigen" not in flags:
        os.environ["XLA_FLAGS"] = (flags + " --xla_cpu_multi_thread_eigen=false").strip()

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)
jax.config.update("jax_platforms", os.environ.get("JAX_PLATFORMS", "") or None)


def cache_dir() -> Path | None:
    """Where compiled programs are kept, or ``None`` if the cache is off."""
    if os.environ.get("ACTIVE_TUBE_XLA_CACHE", "").lower() in ("off", "0", "no"):
        return None
    root = os.environ.get("ACTIVE_TUBE_CACHE")
    base = Path(root) if root else Path.home() / ".cache" / "active-tube"
    return base / "xla"


def _enable_cache() -> None:
    path = cache_dir()
    if path is None:
        return
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:  # an unwritable cache is no cache, not an error
        return
    jax.config.update("jax_compilation_cache_dir", str(path))
    # Every program: the engine's are few and each costs a second or more.
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)


_enable_cache()

import jax.numpy as jnp  # noqa: E402

__all__ = ["jax", "jnp", "cache_dir"]
