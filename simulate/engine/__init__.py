"""The compiled simulation engine (JAX and diffrax): see docs/engine.md.

:mod:`simulate.engine.jaxconfig` is imported first, before anything imports
equinox (through diffrax): equinox reads ``EQX_ON_ERROR`` once, at import, and
only with ``nan`` can the persistent compilation cache store a diffrax solve.
"""

from simulate.engine import jaxconfig  # noqa: F401  (first: the settings must precede equinox)
