"""Scenario keys by their dotted names (``plant.m_b``, ``disturbance[2].value``): the one rule by
which a sweep's parameters and the command line's ``--set`` change a scenario document."""

from __future__ import annotations

import copy
import re
import tomllib
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import InputError

if TYPE_CHECKING:
    from .specs import Scenario

#: a scenario key: table.key, with list[n] (1-based) for an item of an array of tables
KEY = re.compile(r"^[A-Za-z_]\w*(\[\d+\])?(\.[A-Za-z_]\w*(\[\d+\])?)*$")


class UnsettableKeyError(InputError):
    """Why ``key`` cannot be set in the document (the caller names the file and the option)."""


def set_keys(document: dict[str, Any], values: dict[str, Any]) -> dict[str, Any]:
    """A copy of the scenario ``document`` with each key of ``values`` set (tables made as needed);
    UnsettableKeyError naming the key and why it cannot be set."""
    document = copy.deepcopy(document)
    for key, value in values.items():
        if not KEY.match(key):
            raise UnsettableKeyError(f"{key}: not a scenario key (write table.key or list[n].key)")
        node: Any = document
        parts = key.split(".")
        for i, part in enumerate(parts):
            name, _, index = part.partition("[")
            last = i == len(parts) - 1
            if index:
                items = node.get(name)
                n = int(index[:-1])
                if not isinstance(items, list) or not 1 <= n <= len(items):
                    raise UnsettableKeyError(f"{key}: the scenario has no {name}[{n}]")
                if last:
                    raise UnsettableKeyError(f"{key}: a value must name a key inside {name}[{n}]")
                node = items[n - 1]
            elif last:
                node[name] = value
            else:
                node = node.setdefault(name, {})
                if not isinstance(node, dict):
                    raise UnsettableKeyError(f"{key}: {name} is not a table")
    return document


def parse_assignment(text: str) -> tuple[str, Any]:
    """``KEY=VALUE`` of the command line: the value read as a TOML value (``90``, ``true``,
    ``"lqr"``, ``[1, 2]``), else taken as the text itself; UnsettableKeyError without an ``=``."""
    key, equals, raw = text.partition("=")
    if not equals or not key.strip():
        raise UnsettableKeyError(f"{text!r}: write KEY=VALUE, e.g. plant.m_b=90")
    try:
        value = tomllib.loads(f"value = {raw.strip()}")["value"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return key.strip(), value


def load_document(path: str | Path, values: dict[str, Any] | None = None) -> Scenario:
    """The scenario file ``path`` with each key of ``values`` set (as ``wip-fmu run --set`` does:
    the keys become part of what the scenario is); ScenarioError for a key that cannot be set."""
    from dataclasses import replace

    from .loading import from_document
    from .reader import ScenarioError, read_toml

    path = Path(path)
    values = dict(values or {})
    try:
        document = set_keys(read_toml(path), values)
    except UnsettableKeyError as error:
        raise ScenarioError(f"{path}: --set {error}") from None
    return replace(from_document(document, path), overrides=tuple(values.items()))
