"""Scenes for the Python API: :func:`load_scene`, and the overrides every function takes.

An override changes one key of a scene before it is validated, as
``simulate run --set SECTION.KEY=VALUE`` does.  The API takes them in any of
three spellings, all equivalent::

    {"tube.length": 1.5, "initial.seed": 3}          # "section.key" -> value
    {"tube": {"length": 1.5}, "initial": {"seed": 3}}  # section -> {key: value}
    ["tube.length=1.5", "initial.seed=3"]              # the command line's items

Values are numbers, booleans or strings (a string is a TOML string, so
``{"numerics.method": "spectral"}``); in the command-line spelling VALUE is
read as TOML, as on the command line.  ``None`` removes a key, so that it takes
its default (``{"model.laws.activation": None}``: the paper's law), as
``--unset`` does; its item is ``"~model.laws.activation"``.  Every key, with its
unit and default: ``docs/scenes.md``.  An unknown section or key is a
:class:`~simulate.scenes.reading.SceneError` naming the override (as the
command line spells it: ``--set tube.lenght=2``) and the key.
"""

from __future__ import annotations

import json
import math
import numbers
import warnings
from collections.abc import Iterable, Mapping
from pathlib import Path

from simulate.scenes.reading import Scene, SceneError, scene_from_dict
from simulate.scenes.reading import load_scene as _load_scene

__all__ = ["Overrides", "as_scene", "load_scene", "override_items"]

#: What the API's ``overrides`` arguments accept (see the module docstring).
Overrides = Mapping[str, object] | Iterable[str] | None


def _toml(key: str, value: object) -> str:
    """``value`` spelled as a TOML value for the override of ``key``.

    Numpy scalars are converted first: numpy 2 spells ``repr(np.float64(1.5))``
    as ``np.float64(1.5)``, which is not TOML.
    """
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)  # a JSON string is a TOML basic string
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        value = float(value)
        if math.isnan(value):
            return "nan"
        return repr(value) if math.isfinite(value) else ("inf" if value > 0 else "-inf")
    raise SceneError(
        f"overrides: {key} = {value!r} is a {type(value).__name__}; "
        "give a number, a boolean or a string"
    )


def _item(key: str, value: object) -> str:
    """One override item: ``key=VALUE``, or ``~key`` for ``None`` (remove it)."""
    return f"~{key}" if value is None else f"{key}={_toml(key, value)}"


def override_items(overrides: Overrides) -> tuple[str, ...]:
    """``overrides`` in any spelling of the module docstring, as ``section.key=VALUE`` items.

    Raises
    ------
    SceneError
        For a malformed override (neither spelling, a key that is not
        ``section.key``, a value that is not a number, boolean or string).
    """
    if overrides is None:
        return ()
    if isinstance(overrides, str):  # one item, not its characters
        overrides = [overrides]
    if isinstance(overrides, Mapping):
        items = []
        for key, value in overrides.items():
            if not isinstance(key, str):
                raise SceneError(f"overrides: keys must be strings, got {key!r}")
            if isinstance(value, Mapping):  # {"tube": {"length": 1.5}}
                if "." in key:
                    raise SceneError(f"overrides: {key!r} is a key, not a section, but has a table")
                items += [_item(f"{key}.{k}", v) for k, v in value.items()]
            elif "." not in key:
                raise SceneError(
                    f"overrides: {key!r} is not section.key (say 'tube.length'), "
                    "nor a section with a table of keys"
                )
            else:
                items.append(_item(key, value))
        return tuple(items)
    items = list(overrides)
    for item in items:
        if not isinstance(item, str):
            raise SceneError(
                f"overrides: expected 'section.key=VALUE' strings or a mapping, got {item!r}"
            )
    return tuple(items)


def load_scene(name_or_path: str | Path, overrides: Overrides = None) -> Scene:
    """Load and validate a scene file or shipped scene, with overrides.

    Parameters
    ----------
    name_or_path
        A TOML file, or the name of a shipped scene (``"fig3"``; see
        :func:`simulate.scenes.reading.shipped_scenes`).
    overrides
        Keys to change before validation, in any spelling of
        :mod:`simulate.api.scenes` (``{"tube.length": 1.5}``).

    Returns
    -------
    simulate.scenes.reading.Scene
        The validated scene: SI values, with the linear-theory numbers
        (``lambda_lin_m``, ``period_s``) it was resolved with.  What loading
        changed on its own (the file's constants that an override of the laws
        left unused, dropped) is in ``Scene.notes`` and given as a warning.

    Raises
    ------
    SceneError
        For an unknown scene name or file, invalid TOML, an unknown section or
        key, or an invalid value; one line naming the file and the key.
    """
    if not isinstance(name_or_path, str | Path):
        raise SceneError(
            f"scene: expected a scene name or file, got a {type(name_or_path).__name__}"
        )
    return _noted(_load_scene(name_or_path, override_items(overrides)))


def _noted(scene: Scene) -> Scene:
    """``scene``, its :attr:`~simulate.scenes.reading.Scene.notes` given as warnings."""
    for note in scene.notes:
        warnings.warn(f"{scene.name}: {note}", stacklevel=3)
    return scene


def as_scene(scene: Scene | str | Path, overrides: Overrides = None) -> Scene:
    """A :class:`Scene` from a scene, a name or a file, with ``overrides`` applied.

    A :class:`Scene` given with overrides is rebuilt from its
    :meth:`~simulate.scenes.reading.Scene.to_dict` (SI values, so a length
    stays in metres when a parameter changes; give the file or name to keep
    lengths in units of λ_lin).
    """
    if isinstance(scene, Scene):
        items = override_items(overrides)
        if not items:
            return scene
        return _noted(scene_from_dict(scene.to_dict(), scene.source, overrides=items))
    return load_scene(scene, overrides)
