"""A minimal FMI 2.0 and FMI 3.0 co-simulation host on ctypes alone, to run an FMU in a Python
without packages.

Usage: python -I -S bare_host.py FMU VARIABLE STEPS STEP_SIZE; prints VARIABLE after the steps.
"""

import ctypes
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

LOGGER = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p)
ALLOC = ctypes.CFUNCTYPE(ctypes.c_void_p, ctypes.c_size_t, ctypes.c_size_t)
FREE = ctypes.CFUNCTYPE(None, ctypes.c_void_p)


class Callbacks(ctypes.Structure):
    _fields_ = [
        ("logger", LOGGER),
        ("allocateMemory", ALLOC),
        ("freeMemory", FREE),
        ("stepFinished", ctypes.c_void_p),
        ("componentEnvironment", ctypes.c_void_p),
    ]


LOG3 = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p)


def run3(root: Path, md: ET.Element, variable: str, steps: int, h: float) -> float:
    """The same run on FMI 3.0's calls."""
    identifier = md.find("CoSimulation").get("modelIdentifier")
    vr = next(int(v.get("valueReference")) for v in md.find("ModelVariables") if v.get("name") == variable)
    lib = ctypes.CDLL(str(root / "binaries" / "x86_64-linux" / f"{identifier}.so"))
    log = LOG3(lambda _env, _status, _category, message: print("log:", message.decode(), file=sys.stderr))
    lib.fmi3InstantiateCoSimulation.restype = ctypes.c_void_p
    lib.fmi3InstantiateCoSimulation.argtypes = [
        *[ctypes.c_char_p] * 3,
        *[ctypes.c_bool] * 4,
        ctypes.c_void_p,
        ctypes.c_size_t,
        ctypes.c_void_p,
        LOG3,
        ctypes.c_void_p,
    ]
    resources = f"{root / 'resources'}/".encode()
    token = md.get("instantiationToken").encode()
    c = lib.fmi3InstantiateCoSimulation(b"bare", token, resources, False, False, False, False, None, 0, None, log, None)
    assert c, "fmi3InstantiateCoSimulation failed"
    c = ctypes.c_void_p(c)
    b, d = ctypes.c_bool, ctypes.c_double
    lib.fmi3EnterInitializationMode.argtypes = [ctypes.c_void_p, b, d, d, b, d]
    lib.fmi3DoStep.argtypes = [ctypes.c_void_p, d, d, b, *[ctypes.POINTER(b)] * 3, ctypes.POINTER(d)]
    assert lib.fmi3EnterInitializationMode(c, False, 0.0, 0.0, False, 0.0) == 0
    assert lib.fmi3ExitInitializationMode(c) == 0
    flags, last = [b() for _ in range(3)], d()
    for k in range(steps):
        status = lib.fmi3DoStep(c, k * h, h, True, *(ctypes.byref(f) for f in flags), ctypes.byref(last))
        assert status == 0, f"fmi3DoStep failed at step {k}"
    refs, value = (ctypes.c_uint32 * 1)(vr), (ctypes.c_double * 1)()
    assert lib.fmi3GetFloat64(c, refs, ctypes.c_size_t(1), value, ctypes.c_size_t(1)) == 0
    return value[0]


def main(fmu: str, variable: str, steps: int, h: float) -> None:
    with tempfile.TemporaryDirectory() as folder:  # removed after the run
        run(Path(folder), fmu, variable, steps, h)


def run(root: Path, fmu: str, variable: str, steps: int, h: float) -> None:
    zipfile.ZipFile(fmu).extractall(root)
    md = ET.parse(root / "modelDescription.xml").getroot()
    if md.get("fmiVersion", "").startswith("3"):
        print(repr(run3(root, md, variable, steps, h)))
        print(" ".join(sorted({name.split(".")[0] for name in sys.modules})))
        return
    identifier = md.find("CoSimulation").get("modelIdentifier")
    vr = next(int(v.get("valueReference")) for v in md.iter("ScalarVariable") if v.get("name") == variable)
    lib = ctypes.CDLL(str(root / "binaries" / "linux64" / f"{identifier}.so"))
    libc = ctypes.CDLL(None)
    libc.calloc.restype = ctypes.c_void_p
    callbacks = Callbacks(
        LOGGER(lambda *args: print("log:", args[4].decode(), file=sys.stderr)),
        ALLOC(lambda n, s: libc.calloc(n, s)),
        FREE(lambda p: libc.free(ctypes.c_void_p(p))),
        None,
        None,
    )
    lib.fmi2Instantiate.restype = ctypes.c_void_p
    lib.fmi2Instantiate.argtypes = [
        ctypes.c_char_p,
        ctypes.c_int,
        ctypes.c_char_p,
        ctypes.c_char_p,
        ctypes.POINTER(Callbacks),
        ctypes.c_int,
        ctypes.c_int,
    ]
    c = lib.fmi2Instantiate(
        b"bare", 1, md.get("guid").encode(), (root / "resources").as_uri().encode(), ctypes.byref(callbacks), 0, 0
    )
    assert c, "fmi2Instantiate failed"
    c = ctypes.c_void_p(c)
    lib.fmi2SetupExperiment.argtypes = [
        ctypes.c_void_p,
        ctypes.c_int,
        ctypes.c_double,
        ctypes.c_double,
        ctypes.c_int,
        ctypes.c_double,
    ]
    lib.fmi2DoStep.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
    assert lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) == 0
    assert lib.fmi2EnterInitializationMode(c) == 0 and lib.fmi2ExitInitializationMode(c) == 0
    for k in range(steps):
        assert lib.fmi2DoStep(c, k * h, h, 1) == 0, f"fmi2DoStep failed at step {k}"
    refs, value = (ctypes.c_uint * 1)(vr), (ctypes.c_double * 1)()
    assert lib.fmi2GetReal(c, refs, 1, value) == 0
    print(repr(value[0]))
    # sys.modules proves what the FMU's code loaded
    print(" ".join(sorted({name.split(".")[0] for name in sys.modules})))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], int(sys.argv[3]), float(sys.argv[4]))
