"""Scenarios given as a path, a TOML string or a dict."""

from __future__ import annotations

import contextlib
import json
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
        return _hexafly.toml_from_json(json.dumps(dict(scenario))), "scenario.toml"
    if isinstance(scenario, os.PathLike):
        path = os.fspath(scenario)
        with open(path, encoding="utf-8") as f:
            return f.read(), path
    if isinstance(scenario, str):
        # A TOML string holds a newline or an `=`; anything else is a path.
        if "\n" in scenario or "=" in scenario:
            return scenario, "scenario.toml"
        if not os.path.isfile(scenario):
            raise ValueError(f"{scenario}: no such scenario file")
        with open(scenario, encoding="utf-8") as f:
            return f.read(), scenario
    raise TypeError(f"a scenario is a path, a TOML string or a dict, not {type(scenario).__name__}")
