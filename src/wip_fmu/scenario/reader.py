"""The TOML reader of scenario and sweep files: typed reads with one-line ``FILE: key: reason`` errors."""

from __future__ import annotations

import math
import os
import tomllib
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..files import read_bounded


class ScenarioError(InputError):
    """A scenario that cannot be run as written: one line naming the file, the key and the reason."""


MISSING: Any = object()


class Files:
    """The files a document names, each as named (resolved from the document's folder) and where
    its content is found on this machine: itself, unless a sweep's worker was given it by content
    (:mod:`wip_fmu.study.parcel`)."""

    def __init__(self, located: dict[Path, Path] | None = None) -> None:
        self.located = dict(located or {})
        self.named: list[Path] = []

    def find(self, folder: Path, value: str) -> tuple[Path, Path]:
        """(the file as named, where to read it here) for ``value`` written in a document of ``folder``."""
        # realpath, not resolve: a symbolic link loop is then refused where the file is read (ELOOP)
        named = Path(os.path.realpath(folder / value))
        self.named.append(named)
        return named, self.located.get(named, named)


class TomlTable:
    """One TOML table and its dotted path: typed reads, then :meth:`done` rejects what is left."""

    def __init__(self, file: Path, data: dict[str, Any], where: str, files: Files | None = None) -> None:
        self.file, self.data, self.where = file, dict(data), where
        self.files = Files() if files is None else files
        self.known: list[str] = []

    def find(self, value: str) -> tuple[Path, Path]:
        """(the file ``value`` names, where to read it here): see :class:`Files`."""
        return self.files.find(self.file.parent, value)

    def key(self, name: str) -> str:
        return f"{self.where}.{name}" if self.where else name

    def error(self, name: str | None, reason: str) -> ScenarioError:
        return ScenarioError(f"{self.file}: {self.key(name) if name else self.where}: {reason}")

    def raw(self, name: str, default: Any) -> Any:
        """The value as written (no type check), or ``default``; missing and required is an error."""
        self.known.append(name)
        if name not in self.data:
            if default is MISSING:
                raise self.error(name, "missing value")
            return default
        return self.data.pop(name)

    def has(self, name: str) -> bool:
        return name in self.data

    def number(self, name: str, default: Any = MISSING, minimum: float | None = None, above: bool = False) -> Any:
        value = self.raw(name, default)
        if value is default:
            return value
        from ..cosim.values import numeric  # not at import: `wip-fmu list` reads descriptions only

        if not numeric(value):
            raise self.error(name, f"must be a number, got {show(value)}")
        value = float(value)
        if not math.isfinite(value):
            raise self.error(name, f"must be finite, got {value}")
        if minimum is not None and (value <= minimum if above else value < minimum):
            raise self.error(name, f"must be {'>' if above else '>='} {minimum:g}, got {value:g}")
        return value

    def value(self, name: str, default: Any = MISSING) -> Any:
        """A model variable's value: a finite number, true or false, or a string (the variable's
        type judges it when the scenario is bound to the FMUs)."""
        if isinstance(self.data.get(name), bool | str):
            return self.raw(name, default)
        from ..cosim.values import numeric

        if name in self.data and not numeric(self.data[name]):
            raise self.error(name, f"must be a number, true or false, or a string, got {show(self.data[name])}")
        return self.number(name, default)

    def integer(self, name: str, default: Any = MISSING, minimum: int | None = None, maximum: int | None = None) -> Any:
        value = self.raw(name, default)
        if value is default:
            return value
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(name, f"must be an integer, got {show(value)}")
        if minimum is not None and value < minimum:
            raise self.error(name, f"must be >= {minimum}, got {value}")
        if maximum is not None and value > maximum:
            raise self.error(name, f"must be <= {maximum}, got {value}")
        return value

    def string(self, name: str, default: Any = MISSING, choices: tuple[str, ...] | None = None) -> Any:
        value = self.raw(name, default)
        if value is default:
            return value
        if not isinstance(value, str):
            raise self.error(name, f"must be a string, got {show(value)}")
        if choices is not None and value not in choices:
            raise self.error(name, f"must be one of {', '.join(choices)}, got '{value}'")
        return value

    def boolean(self, name: str, default: Any = MISSING) -> Any:
        value = self.raw(name, default)
        if value is not default and not isinstance(value, bool):
            raise self.error(name, f"must be true or false, got {show(value)}")
        return value

    def strings(self, name: str) -> tuple[str, ...]:
        value = self.raw(name, [])
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise self.error(name, f"must be a list of strings, got {show(value)}")
        return tuple(value)

    def table(self, name: str) -> TomlTable:
        value = self.raw(name, {})
        if not isinstance(value, dict):
            raise self.error(name, f"must be a table, got {show(value)}")
        return TomlTable(self.file, value, self.key(name), self.files)

    def tables(self, name: str) -> list[TomlTable]:
        value = self.raw(name, [])
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise self.error(name, f"must be an array of tables ([[{name}]]), got {show(value)}")
        return [TomlTable(self.file, v, f"{self.key(name)}[{i + 1}]", self.files) for i, v in enumerate(value)]

    def rest(self) -> dict[str, Any]:
        """The keys not read yet (and forget them)."""
        rest, self.data = self.data, {}
        return rest

    def done(self) -> None:
        for name in self.data:
            expected = f" (expected: {', '.join(self.known)})" if self.known else ""
            raise self.error(name, f"unknown key{expected}")


def is_number(text: str) -> bool:
    """Whether ``text`` reads as a number (a CSV cell, a runs.csv value)."""
    try:
        float(text)
    except ValueError:
        return False
    return True


def show(value: Any) -> str:
    kind = {bool: "a boolean", str: "a string", list: "a list", dict: "a table"}.get(type(value))
    return f"{kind} {value!r}" if kind and not isinstance(value, list | dict) else kind or repr(value)


def read_heading(path: Path) -> tuple[str, bool]:
    """A scenario or sweep file's one-line ``description`` and whether it is a sweep (it has
    ``[[parameter]]`` tables): ('', False) when the file has none or cannot be read (a FIFO, a
    device, a link loop: ``wip-fmu list`` lists what it can and waits on nothing)."""
    try:
        document = _parse(path)
    except (OSError, ValueError, RecursionError):
        return "", False
    description = document.get("description", "")
    return description if isinstance(description, str) else "", "parameter" in document


def _shipped_hint(path: Path, kind: str) -> str:
    """A pointer to the shipped file that a path which does not exist was meant to be, if any."""
    from ..locations import shipped
    from ..suggest import did_you_mean

    folder = shipped(f"{kind}s")
    names = [p.stem for p in folder.glob("*.toml")] if folder.is_dir() else []
    if path.stem in names:
        return f" (a shipped {kind} has that name: wip-fmu {'run' if kind == 'scenario' else 'sweep'} {path.stem})"
    return did_you_mean(path.stem, names)


def read_toml(path: Path, kind: str = "scenario") -> dict[str, Any]:
    """The TOML document of a ``kind`` file; a missing, unreadable or invalid file is a ScenarioError."""
    try:
        return _parse(path)
    except FileNotFoundError:
        raise ScenarioError(f"{path}: no such {kind} file{_shipped_hint(path, kind)}") from None
    except OSError as error:
        raise ScenarioError(f"{path}: cannot read: {error.strerror or error}") from None
    except UnicodeDecodeError as error:
        raise ScenarioError(f"{path}: not UTF-8 text: byte {error.start} is {error.object[error.start]:#04x}") from None
    except tomllib.TOMLDecodeError as error:
        raise ScenarioError(f"{path}: not valid TOML: {error}") from None
    except RecursionError:
        raise ScenarioError(f"{path}: not valid TOML: arrays or tables nested too deeply") from None


#: the largest scenario or sweep file read (a table of samples belongs in a CSV file)
MAX_FILE_BYTES = 1 << 20
#: the deepest nesting of arrays and tables read
MAX_DEPTH = 16


def _parse(path: Path) -> dict[str, Any]:
    data = read_bounded(path, MAX_FILE_BYTES)
    if len(data) > MAX_FILE_BYTES:
        raise ScenarioError(f"{path}: larger than {MAX_FILE_BYTES >> 20} MiB: not a scenario or sweep file")
    document = tomllib.loads(data.decode("utf-8"))
    stack: list[tuple[dict[str, Any] | list[Any], int]] = [(document, 1)]
    while stack:  # no key of ours is nested deeper; what is would overflow the copies made later
        node, depth = stack.pop()
        if depth > MAX_DEPTH:
            raise ScenarioError(f"{path}: arrays or tables nested more than {MAX_DEPTH} deep")
        children = node.values() if isinstance(node, dict) else node
        stack += [(child, depth + 1) for child in children if isinstance(child, dict | list)]
    return document
