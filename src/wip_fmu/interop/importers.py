"""The importing tools the matrix (:mod:`.matrix`) runs one FMU of the cross-check tree in: fmpy,
the FMI Compliance Checker, fmusim, FMI Library 3.0 in a C host of ours, and the engines libcosim
and Ecos through their Python APIs,
each found where it is installed, each run with the case's ``_in.csv`` and options, answering
None or what went wrong.
"""

from __future__ import annotations

import functools
import os
import subprocess
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

#: where a build of the FMI Compliance Checker is looked for (docs/tools.md says how to build it)
FMUCHECK = Path.home() / ".cache" / "fmucheck" / "bin" / "fmuCheck.linux64"

#: where a build of fmusim is looked for (docs/tools.md says how to build it)
FMUSIM = Path.home() / ".cache" / "fmusim" / "bin" / "fmusim"

#: where tools/build-fmil3.sh installs FMI Library 3.0
FMIL = Path.home() / ".cache" / "fmil3" / "install"


@dataclass(frozen=True)
class Case:
    """One FMU of the tree: its model, FMI version, type (cs, me) and folder."""

    model: str
    fmi: int
    kind: str
    folder: Path

    @property
    def fmu(self) -> Path:
        return self.folder / f"{self.model}.fmu"

    def file(self, suffix: str) -> Path:
        return self.folder / f"{self.model}{suffix}"

    def options(self) -> dict[str, float]:
        from fmpy.util import read_ref_opt_file

        return read_ref_opt_file(str(self.file("_ref.opt")))


@dataclass(frozen=True)
class Outcome:
    """What an importer did with a case: passed (its result bears the reference out) or not, why."""

    passed: bool
    reason: str = ""


class Importer:
    """An importing tool: its name and version, the cases it takes, how it runs one into ``out``
    (a CSV by the cross-check's rules) or says why it did not."""

    name = ""

    def version(self) -> str | None:
        """Its version, or None when it is not installed here."""
        raise NotImplementedError

    def takes(self, case: Case) -> bool:
        return True

    def run(self, case: Case, out: Path) -> str | None:
        """Run ``case`` writing ``out``; None, or what went wrong."""
        raise NotImplementedError


class Fmpy(Importer):
    name = "FMPy"

    def version(self) -> str | None:
        import fmpy

        return fmpy.__version__

    def run(self, case: Case, out: Path) -> str | None:
        from fmpy import simulate_fmu
        from fmpy.util import read_csv, write_csv

        options = case.options()
        given = case.file("_in.csv")
        result = simulate_fmu(
            str(case.fmu),
            start_time=options["StartTime"],
            stop_time=options["StopTime"],
            step_size=options["StepSize"],
            output_interval=options["StepSize"],
            input=read_csv(str(given)) if given.is_file() else None,
            fmi_type="ModelExchange" if case.kind == "me" else "CoSimulation",
        )
        write_csv(str(out), result)
        return None


class NativeImporter(Importer):
    """An importer that is a program: found at ``$<variable>``, else at ``default``; it is asked
    for its version with ``version_option`` and runs with nothing but PATH in its environment."""

    variable = ""
    default = Path()
    version_option = "--version"

    def _binary(self) -> Path | None:
        found = Path(os.environ.get(self.variable) or self.default)
        return found if found.is_file() else None

    def _version_text(self) -> str | None:
        binary = self._binary()
        if binary is None:
            return None
        done = subprocess.run([str(binary), self.version_option], capture_output=True, text=True, timeout=60)
        return done.stdout + done.stderr if done.returncode == 0 else ""


class FmuCheck(NativeImporter):
    """The FMI Compliance Checker (FMI 1.0 and 2.0), built as docs/tools.md says, or
    $WIP_FMU_FMUCHECK; with its input file option."""

    name = "FMUChecker"
    variable, default, version_option = "WIP_FMU_FMUCHECK", FMUCHECK, "-v"

    def version(self) -> str | None:
        text = self._version_text()
        if text is None:
            return None
        # it names no release: "FMI compliance checker Test [FMILibrary: Test] build date: Dec 18 2026"
        lines = text.strip().splitlines()
        built = lines[0].split("build date:")[-1].split() if lines and "build date:" in lines[0] else []
        return "built-" + "-".join(built) if built else "unknown"

    def takes(self, case: Case) -> bool:
        return case.fmi == 2

    def run(self, case: Case, out: Path) -> str | None:
        options = case.options()
        command = [str(self._binary()), "-l", "2", "-n", "0", "-h", repr(options["StepSize"])]
        command += ["-s", repr(options["StopTime"]), "-o", str(out)]
        if case.file("_in.csv").is_file():
            command += ["-i", str(case.file("_in.csv"))]
        with tempfile.TemporaryDirectory(prefix="wipfmu_fmucheck_") as tmp:
            done = subprocess.run(
                [*command, "-t", tmp, str(case.fmu)], capture_output=True, text=True, timeout=600, env=_bare_env()
            )
        if done.returncode != 0:
            return f"exit {done.returncode}: {(done.stderr or done.stdout).strip()[-500:]}"
        return None


class Fmusim(NativeImporter):
    """fmusim, the Reference-FMUs' importer (FMI 2.0 and 3.0, CS and ME), from
    a build as docs/tools.md says, or $WIP_FMU_FMUSIM; its input file option."""

    name = "fmusim"
    variable, default = "WIP_FMU_FMUSIM", FMUSIM

    def version(self) -> str | None:
        text = self._version_text()
        if text is None:
            return None
        words = text.split()  # "fmusim v0.0.39 (x86_64-linux)"
        return words[1].lstrip("v") if len(words) > 1 else "unknown"

    def run(self, case: Case, out: Path) -> str | None:
        options = case.options()
        command = [str(self._binary()), "--interface-type", case.kind, "--stop-time", repr(options["StopTime"])]
        command += ["--output-interval", repr(options["StepSize"]), "--output-file", str(out)]
        if case.kind == "me":  # CVode on the FMU's tolerance (fmusim does not read it from the FMU)
            command += ["--solver", "cvode", "--tolerance", "1e-8"]
        if case.file("_in.csv").is_file():
            command += ["--input-file", str(case.file("_in.csv"))]
        done = subprocess.run([*command, str(case.fmu)], capture_output=True, text=True, timeout=600, env=_bare_env())
        if done.returncode != 0:
            return f"exit {done.returncode}: {(done.stderr or done.stdout).strip()[-500:]}"
        return None


class Fmil3(Importer):
    """FMI Library 3.0 (modelon-community/fmi-library, from tools/build-fmil3.sh, or $WIP_FMU_FMIL)
    in a small C host of ours (``fmil3_host.c``, compiled against it into the user's cache at its
    first use): FMI 3.0 co-simulation FMUs, in a process without Python (PATH only)."""

    name = "FMILibrary"

    def _root(self) -> Path | None:
        root = Path(os.environ.get("WIP_FMU_FMIL") or FMIL)
        return root if (root / "include" / "fmilib.h").is_file() and (root / "lib" / "libfmilib.a").is_file() else None

    def version(self) -> str | None:
        root = self._root()
        if root is None:
            return None
        stamp = root / "VERSION"
        return stamp.read_text().strip() if stamp.is_file() else "unknown"

    def takes(self, case: Case) -> bool:
        return case.fmi == 3 and case.kind == "cs"

    def _host(self, root: Path) -> Path:
        """The host compiled against the library at ``root`` (NativeBuildError when it fails)."""
        from ..native.cache import compiled

        library = root / "lib" / "libfmilib.a"
        command = ["gcc", "-O2", "-o", "host", "fmil3_host.c", f"-I{root / 'include'}", str(library), "-ldl", "-lm"]
        built = f"{library.stat().st_size}:{library.stat().st_mtime_ns}".encode()
        return compiled("fmil3_host", command, [Path(__file__).with_name("fmil3_host.c")], "host", built)

    def run(self, case: Case, out: Path) -> str | None:
        from ..native import NativeBuildError

        root = self._root()
        assert root is not None  # version() found it
        try:
            host = self._host(root)
        except NativeBuildError as error:
            return str(error).splitlines()[0]
        options = case.options()
        if options["StartTime"] != 0.0:
            return f"a start time of {options['StartTime']:g} s (the host starts at 0)"
        with tempfile.TemporaryDirectory(prefix="wipfmu_fmil3_") as unpacked:
            timing = [repr(options["StepSize"]), repr(options["StopTime"])]
            command = [str(host), str(case.fmu), unpacked, *timing, str(out)]
            if case.file("_in.csv").is_file():
                command.append(str(case.file("_in.csv")))
            done = subprocess.run(command, capture_output=True, text=True, timeout=600, env=_bare_env())
        if done.returncode != 0:
            return f"exit {done.returncode}: {done.stderr.strip()[-500:]}"
        return None


class Engine(Importer):
    """A co-simulation engine's API with the FMU as its only component (libcosim through libcosimpy,
    Ecos through ecospy): each input set from ``_in.csv`` before each step (linear between its
    rows, exact at them), the outputs read at the start and after each step; co-simulation FMUs of
    the FMI versions ``versions`` (libcosim 0.11 reads no FMI 3.0 and crashes its process on one)."""

    def __init__(self, engine: str, name: str, distribution: str, versions: tuple[int, ...]) -> None:
        self.engine, self.name, self.distribution, self.versions = engine, name, distribution, versions

    def version(self) -> str | None:
        from ..distributions import installed_version

        return installed_version(self.distribution)

    def takes(self, case: Case) -> bool:
        return case.fmi in self.versions and case.kind == "cs"

    def run(self, case: Case, out: Path) -> str | None:
        import numpy as np
        from fmpy import read_model_description
        from fmpy.util import read_csv, write_csv

        from .engines import EngineError, run_fmu

        options = case.options()
        if options["StartTime"] != 0.0:
            return f"a start time of {options['StartTime']:g} s (the engines start at 0)"
        step, stop = options["StepSize"], options["StopTime"]
        inputs: dict[str, Callable[[float], float]] = {}
        if case.file("_in.csv").is_file():
            given = read_csv(str(case.file("_in.csv")))
            for n in (n for n in given.dtype.names if n != "time"):
                inputs[n] = functools.partial(np.interp, xp=given["time"], fp=given[n])
        description = read_model_description(str(case.fmu))
        outputs = [
            v.name for v in description.modelVariables if v.causality == "output" and v.type in ("Real", "Float64")
        ]
        try:
            rows = run_fmu(self.engine, case.fmu, step, round(stop / step), inputs, outputs)
        except EngineError as error:
            return str(error)
        result = np.array([tuple(row) for row in rows], dtype=[("time", float), *((o, float) for o in outputs)])
        write_csv(str(out), result)
        return None


class EcosCli(Importer):
    """The ``ecos`` program of the ecospy wheel (the Ecos command line), a native process with
    nothing but PATH (and the tbb wheel's library folder for the program itself): ``ecos simulate
    --path MODEL.fmu``, the inputs of ``_in.csv`` given as a scenario file (an action per row, at
    its time, applied before the step from there), its CSV read back (six decimals)."""

    name = "Ecos-CLI"

    def version(self) -> str | None:
        from ..distributions import installed_version

        return installed_version("ecospy")

    def takes(self, case: Case) -> bool:
        return case.kind == "cs"

    def run(self, case: Case, out: Path) -> str | None:
        import csv

        import numpy as np
        from fmpy.util import read_csv, write_csv

        from . import engines, hosts

        options = case.options()
        step, stop = options["StepSize"], options["StopTime"]
        try:
            program, env = hosts.ecos_program()
        except engines.EngineError as error:
            return str(error)
        instance = "instance"  # what the program names a single FMU (its tool/cli/simulate.hpp)
        with tempfile.TemporaryDirectory(prefix="wipfmu_ecoscli_") as folder, hosts.scratch_files(Path(folder)) as tmp:
            command = [str(program), "simulate", "--path", str(case.fmu), "--stepSize", repr(step)]
            command += ["--stopTime", repr(stop + 0.5 * step)]  # it adds float steps: half a step more
            if case.file("_in.csv").is_file():
                scenario = Path(folder) / "inputs.xml"
                scenario.write_text(_ecos_scenario(read_csv(str(case.file("_in.csv"))), instance, 0.25 * step))
                command += ["--scenarioConfig", str(scenario)]
            done = subprocess.run(
                command, cwd=folder, env={**env, "TMPDIR": tmp}, capture_output=True, text=True, timeout=600
            )
            if done.returncode != 0:
                return f"exit {done.returncode}: {(done.stdout + done.stderr).strip()[-500:]}"
            written = Path(folder) / f"{case.model}.csv"
            if not written.is_file():
                return f"it wrote no {written.name}: {(done.stdout + done.stderr).strip()[-300:]}"
            with open(written) as file:
                rows = list(csv.reader(file, skipinitialspace=True))
        header = rows[0]
        prefix, suffix = f"{instance}::", "[REAL]"
        # (FMI 3.0's independent variable is a Float64 named time: the table's own time column stays)
        columns = [
            (i, name[len(prefix) : -len(suffix)])
            for i, name in enumerate(header)
            if name.startswith(prefix) and name.endswith(suffix) and name != f"{prefix}time{suffix}"
        ]
        time_column = next(i for i, name in enumerate(header) if name.strip().lower().startswith("time"))
        data = [(float(row[time_column]), *(float(row[i]) for i, _ in columns)) for row in rows[1:] if row]
        result = np.array(data, dtype=[("time", float), *((name, float) for _, name in columns)])
        write_csv(str(out), result)
        return None


def _ecos_scenario(given, instance: str, eps: float) -> str:  # noqa: ANN001 - fmpy's structured array
    """An Ecos scenario file setting each input column of ``given`` at each of its rows' times."""
    from xml.sax.saxutils import quoteattr

    names = [n for n in given.dtype.names if n != "time"]
    lines = ['<?xml version="1.0" encoding="UTF-8"?>']
    lines.append(f'<ecos:Scenario xmlns:ecos="{ECOS_SCENARIO}" eps="{eps!r}">')
    for row in given:
        lines.append(f'  <ecos:action t="{float(row["time"])!r}">')
        for name in names:
            value = f'<ecos:real value="{float(row[name])!r}"/>'
            lines.append(f"    <ecos:variable id={quoteattr(f'{instance}::{name}')}>{value}</ecos:variable>")
        lines.append("  </ecos:action>")
    lines.append("</ecos:Scenario>")
    return "\n".join(lines) + "\n"


#: the namespace of Ecos's scenario files (its resources/schema/ScenarioConfig.xsd)
ECOS_SCENARIO = "http://github.com/Ecos-platform/libecos/resources/schema/ScenarioConfig"


def _bare_env() -> dict[str, str]:
    """A native importer's environment: PATH only (no Python of ours preloaded or pointed at), and
    the temporary folder this process uses (where an importer unpacks an FMU)."""
    return {"PATH": "/usr/bin:/bin", "TMPDIR": tempfile.gettempdir()}


IMPORTERS: tuple[Importer, ...] = (
    Fmpy(),
    FmuCheck(),
    Fmusim(),
    Fmil3(),
    Engine("libcosim", "libcosim", "libcosimpy", (2,)),
    Engine("ecos", "Ecos", "ecospy", (2, 3)),
    EcosCli(),
)
