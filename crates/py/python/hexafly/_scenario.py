"""Scenarios given as a path, a TOML string or a dict."""

from __future__ import annotations

import contextlib
import json
import math
import os
from typing import Any, Iterator, Mapping, Tuple, Union

from . import _hexafly

ScenarioLike = Union[str, "os.PathLike[str]", Mapping[str, Any]]

#: The paper's step reference (1 m, then 2 m from 5 s), 20 s, every controller.
DEFAULT_SCENARIO = """
name = "step"
duration = 20.0
[reference]
kind = "steps"
steps = [[0.0, 1.0], [5.0, 2.0]]
"""


@contextlib.contextmanager
def named(scenario: ScenarioLike) -> Iterator[None]:
    """Errors about a dict or a TOML string name it as such, not as the
    ``scenario.toml`` it is read as."""
    try:
        yield
    except ValueError as e:
        msg = str(e)
        what = "the scenario dict" if isinstance(scenario, Mapping) else "the scenario string"
        inline = isinstance(scenario, Mapping) or (isinstance(scenario, str) and ("\n" in scenario or "=" in scenario))
        if inline and msg.startswith("scenario.toml"):
            raise ValueError(what + msg[len("scenario.toml") :]) from None
        raise


def scenario_text(scenario: ScenarioLike) -> Tuple[str, str]:
    """(TOML text, path naming it in messages and resolving its relative files).

    A dict or a TOML string is named ``scenario.toml`` in the working folder:
    its output name defaults to ``scenario`` and its relative files (a CSV
    reference) resolve against the working folder.
    """
    if isinstance(scenario, Mapping):
        return _hexafly.toml_from_json(to_json(dict(scenario), "the scenario dict")), "scenario.toml"
    if isinstance(scenario, os.PathLike):
        return read_file(os.fspath(scenario))
    if isinstance(scenario, str):
        # A TOML string holds a newline or an `=`; anything else is a path.
        if "\n" in scenario or "=" in scenario:
            return scenario, "scenario.toml"
        return read_file(scenario)
    raise TypeError(f"a scenario is a path, a TOML string or a dict, not {type(scenario).__name__}")


def read_file(path: str) -> Tuple[str, str]:
    """A scenario file's text, with the command line's checks (a regular
    file of at most 1 MiB of UTF-8; ``/dev/zero`` is refused, not read)."""
    shown = path if len(path) <= 200 else f"{path[:200]}… ({len(path)} characters)"
    if "\0" in path:
        raise ValueError(f"{shown!r}: a file name cannot hold a NUL character")
    if not os.path.lexists(path):
        raise ValueError(f"{shown}: no such scenario file")
    return _hexafly.read_scenario(path), path


def to_json(value: Any, what: str) -> str:
    """``value`` as JSON for the Rust side; a NaN or an infinity is refused
    naming its key (JSON has no such numbers, and no setting takes one)."""

    def check(v: Any, key: str) -> None:
        if isinstance(v, float) and not math.isfinite(v):
            raise ValueError(f"{what}: {key} is {v}, but settings take finite numbers")
        if isinstance(v, Mapping):
            for k, x in v.items():
                check(x, f"{key}.{k}" if key else str(k))
        elif isinstance(v, (list, tuple)):
            for i, x in enumerate(v):
                check(x, f"{key}[{i}]")

    check(value, "")
    try:
        return json.dumps(value, allow_nan=False)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{what}: {e}") from None
