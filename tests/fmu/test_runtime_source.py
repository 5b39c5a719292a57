"""The C runtimes as source: compiled against the FMI standard's own headers with every warning an
error, exporting exactly the standard's functions, and each function's allowed states in one table."""

from __future__ import annotations

import re
import subprocess

import pytest

from wip_fmu.native import RUNTIMES, SHARED, STANDARD, STRICT_FLAGS, compile_runtime, standard_headers


def standard_functions(fmi: int) -> list[str]:
    """The functions that the standard's header declares for export (FMI2_Export / FMI3_Export),
    for FMI 2.0 those of Co-Simulation (the FMUs are not for FMI 2.0's Model Exchange: its own
    section of fmi2Functions.h is left out)."""
    text = (standard_headers() / STANDARD[fmi][0]).read_text()
    if fmi == 2:
        start = text.rindex("Functions for FMI2 for Model Exchange")
        text = text[:start] + text[text.rindex("Functions for FMI2 for Co-Simulation") :]
    return sorted(set(re.findall(rf"FMI{fmi}_Export\s+\w+TYPE\s+(fmi{fmi}\w+);", text)))


@pytest.mark.parametrize("fmi", [2, 3])
def test_the_runtime_compiles_with_every_warning_an_error(fmi, tmp_path):
    library = tmp_path / "runtime.so"
    library.write_bytes(compile_runtime(fmi, STRICT_FLAGS))  # NativeBuildError with the compiler's output
    exported = subprocess.run(["nm", "-D", "--defined-only", str(library)], capture_output=True, text=True, check=True)
    names = sorted(line.split()[-1] for line in exported.stdout.splitlines())
    assert names == standard_functions(fmi)  # all the standard's functions, and nothing of ours


@pytest.mark.parametrize("fmi", [2, 3])
def test_each_function_with_an_instance_has_one_row_in_the_state_table(fmi):
    from wip_fmu.native import HERE

    header = HERE / "fmi3_runtime.h"  # FMI 3.0's table, shared by its units
    source = "\n".join(p.read_text() for p in (*RUNTIMES[fmi], *([header] if fmi == 3 else [])))
    table = source[source.index(f"#define FMI{fmi}_CALLS(X)") :]
    table = table[: table.index("\n#define AS_INDEX")]
    rows = re.findall(rf"X\((fmi{fmi}\w+), ", table)
    without_instance = {"GetVersion", "GetTypesPlatform", "Instantiate", "FreeInstance"}
    expected = [f for f in standard_functions(fmi) if not f.startswith(tuple(f"fmi{fmi}{w}" for w in without_instance))]
    assert sorted(rows) == expected and len(rows) == len(set(rows))
    # and every guard names its own function's row
    guards = re.findall(
        r"^(?:\w+ )+\**(fmi\w+)\([^)]*\)[^{]*\{\s*(?:\([^;]*;\s*)*"
        r"(?:BEGIN|UNSUPPORTED|NO_CLOCKS|BEGIN_STATUS)\((fmi\w+)",
        source,
        re.M,
    )
    assert guards and all(function == row for function, row in guards), [g for g in guards if g[0] != g[1]]


def test_no_function_name_is_written_as_a_string_literal():
    """Messages name their call through __func__ and the table's rows, never a hand-typed copy."""
    for path in (
        *(p for units in RUNTIMES.values() for p in units),
        *(p for p in SHARED if p.name != "carried_python.c"),
    ):
        code = re.sub(r"/\*.*?\*/|#include .*", "", path.read_text(), flags=re.S)
        assert not re.findall(r'"fmi[23][A-Z]\w*', code), path.name
