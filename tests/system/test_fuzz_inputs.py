"""Generated bad input, the way a fuzzer would make it: the shipped scenario and sweep files with
their numbers replaced by extremes, their bytes damaged, their nesting deepened. Each must load
and bind, or be refused with one line (an InputError, exit 2 at the command line); nothing else
may escape (a traceback), and a refusal comes before anything runs."""

from __future__ import annotations

import random
import re
import shutil
from pathlib import Path

import pytest

from wip_fmu.errors import InputError
from wip_fmu.scenario import bind, load
from wip_fmu.study import sweep_file

ROOT = Path(__file__).parents[2]
NUMBER = re.compile(r"(?<![\w.\"'])-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?(?![\w.])")
EXTREMES = ["0", "-1", "5e-324", "1e-12", "1e12", "1e308", "-1e308", "10000000000", "inf", "nan", "-0.0"]


def mutations(folder: str, count: int, seed: int) -> list[tuple[str, int, str]]:
    """(file name, which number, its replacement), drawn with a fixed seed."""
    cases = []
    for path in sorted((ROOT / folder).glob("*.toml")):
        n = len(NUMBER.findall(path.read_text()))
        cases += [(path.name, i, value) for i in range(n) for value in EXTREMES]
    return random.Random(seed).sample(cases, min(count, len(cases)))


def replaced(text: str, which: int, value: str) -> str:
    matches = list(NUMBER.finditer(text))
    match = matches[which]
    return text[: match.start()] + value + text[match.end() :]


@pytest.fixture(scope="module")
def copies(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The shipped scenarios and sweeps with their data files, where the mutants are written."""
    root = tmp_path_factory.mktemp("inputs")
    shutil.copytree(ROOT / "scenarios", root / "scenarios")
    shutil.copytree(ROOT / "sweeps", root / "sweeps")
    return root


def refused_in_one_line(error: InputError, path: Path) -> None:
    message = str(error)
    assert "\n" not in message and message.startswith(str(path)), message


@pytest.mark.parametrize("name, which, value", mutations("scenarios", 120, seed=1))
def test_a_scenario_with_an_extreme_number_binds_or_is_one_line(copies, fmus, name, which, value):
    path = copies / "scenarios" / f"mutant_{which}_{name}"
    path.write_text(replaced((copies / "scenarios" / name).read_text(), which, value))
    try:
        setup = bind(load(path), next(iter(fmus.values())).parent)
    except InputError as error:
        refused_in_one_line(error, path)
        return
    assert setup.settings.problem() is None


@pytest.mark.parametrize("name, which, value", mutations("sweeps", 60, seed=2))
def test_a_sweep_with_an_extreme_number_loads_or_is_one_line(copies, name, which, value):
    path = copies / "sweeps" / f"mutant_{which}_{name}"
    path.write_text(replaced((copies / "sweeps" / name).read_text(), which, value))
    try:
        sweep = sweep_file.load(path)
    except InputError as error:
        refused_in_one_line(error, path)
        return
    assert 1 <= len(sweep.runs()) <= sweep_file.MAX_RUNS


def damaged(data: bytes, rng: random.Random) -> bytes:
    kind = rng.choice(["flip", "insert", "truncate", "duplicate", "nul"])
    at = rng.randrange(len(data))
    if kind == "flip":
        return data[:at] + bytes([rng.randrange(256)]) + data[at + 1 :]
    if kind == "insert":
        return data[:at] + rng.choice([b"\xff", b"\xc3", b"[", b"]", b"=", b'"', b"\n[a]\n"]) + data[at:]
    if kind == "truncate":
        return data[:at]
    if kind == "nul":
        return data[:at] + b"\0" + data[at:]
    lines = data.splitlines(keepends=True)
    i = rng.randrange(len(lines))
    return b"".join(lines[: i + 1] + lines[i:])


@pytest.mark.parametrize("seed", range(80))
def test_a_damaged_scenario_file_loads_or_is_one_line(copies, seed):
    rng = random.Random(seed)
    source = rng.choice(sorted((copies / "scenarios").glob("[!m]*.toml")))
    path = copies / "scenarios" / f"damaged_{seed}.toml"
    path.write_bytes(damaged(source.read_bytes(), rng))
    try:
        load(path)
    except InputError as error:
        refused_in_one_line(error, path)


@pytest.mark.parametrize(
    "text",
    ["x = " + "[" * 1000 + "]" * 1000, "[" + ".".join(["a"] * 1000) + "]", "[[" + ".".join(["e"] * 500) + "]]"],
    ids=["arrays", "tables", "arrays-of-tables"],
)
def test_deep_nesting_is_one_line(tmp_path, text):
    path = tmp_path / "deep.toml"
    path.write_text(text + "\n")
    with pytest.raises(InputError) as error:
        load(path)
    refused_in_one_line(error.value, path)
