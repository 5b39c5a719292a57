"""What an FMU's slaves need of the building Python, found by importing them (run by ``carried.py``).

    python -S -s carry_probe.py RESOURCES OUT MODULE... [-- OPTIONAL...]
    python -S -s carry_probe.py --compile STDLIB OUT SOURCE...

Run by the building interpreter with no site packages and ``PYTHONHASHSEED=0``. It puts RESOURCES
(an FMU's resources folder as the build lays it out, the bundled code and slave scripts in it)
first on ``sys.path``, imports each MODULE (the slave scripts) and each OPTIONAL one (what the
bundled code imports inside functions; one that is missing is left out, as the code does), and
only then takes note of what is loaded, before it imports anything for itself. It writes into OUT:

- ``stdlib/``: every standard-library module then loaded that is Python source, compiled to an
  unchecked-hash ``.pyc`` file named by its place in the standard library (no path of this
  machine inside; ``carried.py`` packs them);
- ``carried.json``: the extension modules then loaded (their files, for ``lib-dynload/``) and the
  other shared libraries then mapped that neither glibc nor Python is (``libffi`` for ``ctypes``,
  ``libuuid`` for ``uuid``...).

With ``--compile`` it compiles each SOURCE (a path under STDLIB, another platform's standard
library) into OUT the same way, for that platform's ``stdlib.zip``.
"""

import sys

#: the libraries every glibc system has (the start of their file names): never carried
GLIBC = ("ld-linux", "libc.", "libm.", "libpthread.", "libdl.", "librt.", "libutil.", "libresolv.", "libmvec.")


def loaded() -> tuple[dict[str, tuple[str, bool]], list[str]]:
    """Name -> origin of every module loaded now, and the shared libraries mapped now."""
    modules = {}
    for name, module in list(sys.modules.items()):
        origin = getattr(getattr(module, "__spec__", None), "origin", None)
        if origin in (None, "built-in", "frozen"):
            origin = getattr(module, "__file__", None)
        if origin:
            modules[name] = (origin, hasattr(module, "__path__"))
    with open("/proc/self/maps") as maps:
        libraries = sorted({line.split(None, 5)[5].strip() for line in maps if len(line.split(None, 5)) == 6})
    return modules, [path for path in libraries if ".so" in path]


def main(resources: str, out: str, modules: list[str], optional: list[str]) -> None:
    sys.path.insert(0, resources)
    sys.dont_write_bytecode = True
    for name in modules:
        __import__(name)
    for name in optional:
        try:
            __import__(name)
        except ImportError:  # an optional import (numpy in pythonfmu3): the slave does without it too
            pass
    found, mapped = loaded()
    write(found, mapped, out)


def write(found: dict[str, tuple[str, bool]], mapped: list[str], out: str) -> None:
    import json
    import sysconfig
    from pathlib import Path

    roots = [Path(sysconfig.get_paths()[key]).resolve() for key in ("stdlib", "platstdlib")]
    extensions = set()
    sources = {}
    for name in sorted(found):
        origin, package = found[name]
        path = Path(origin).resolve()
        if not any(path.is_relative_to(root) for root in roots) or "site-packages" in path.parts:
            continue
        if path.suffix == ".so":
            extensions.add(str(path))
        if path.suffix != ".py" or (not package and path.stem != name.rpartition(".")[2]):
            continue  # not source, or an alias (os.path is posixpath, _frozen_importlib importlib._bootstrap)
        sources["/".join(name.split(".")) + ("/__init__" if package else "") + ".py"] = path.read_bytes()
    compile_modules(sources, Path(out) / "stdlib")
    libraries = set()
    for library in mapped:
        path = Path(library)
        if path.name.startswith(("libpython", *GLIBC)) or "lib-dynload" in path.parts or not path.is_file():
            continue
        libraries.add(str(path.resolve()))
    carried = {"extensions": sorted(extensions), "libraries": sorted(libraries)}
    (Path(out) / "carried.json").write_text(json.dumps(carried))


def compile_modules(sources: dict, out) -> None:  # noqa: ANN001 - a pathlib.Path: the probe imports nothing first
    """Each source (its path in the standard library -> content) compiled into ``out`` as an
    unchecked-hash ``.pyc`` file of the same path (the file name inside is that path too)."""
    import importlib.util

    # the format the import system reads: CPython's own writer (private, in every 3.x since 3.7)
    from importlib._bootstrap_external import _code_to_hash_pyc  # type: ignore[attr-defined]

    for inside, source in sorted(sources.items()):
        code = compile(source, inside, "exec", dont_inherit=True, optimize=0)
        target = out / (inside + "c")
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(bytes(_code_to_hash_pyc(code, importlib.util.source_hash(source), checked=False)))


if __name__ == "__main__":
    args = sys.argv[1:]
    if args[0] == "--compile":
        from pathlib import Path

        root = Path(args[1])
        compile_modules({name: (root / name).read_bytes() for name in args[3:]}, Path(args[2]))
        sys.exit(0)
    split = args.index("--") if "--" in args else len(args)
    main(args[0], args[1], args[2:split], args[split + 1 :])
