"""fmu-manipulation-toolbox's container library for a Linux platform its wheel ships no binary for
(AArch64; the wheel has linux64, win64 and darwin64), or one for a newer glibc than the FMUs target
(its linux64 library needs 2.34; ours 2.17, ``native/source_build.py``): compiled with the pinned zig from the C
sources of the toolbox's sdist (pinned by version and sha256 in ``native/pins.toml``), the two
folder names its ``fmu.h`` gives the embedded FMUs' binaries on Linux set to the platform's, and
kept in the user's cache (``native/cache.py``)."""

from __future__ import annotations

import io
import tarfile
import tempfile
from pathlib import Path

from ..native.platforms import PLATFORMS, PlatformUnavailableError, compiler_command, pins, zig_environment

#: the library's translation units (the sdist's container/CMakeLists.txt, CONTAINER_SOURCES)
UNITS = (
    "config.c", "container.c", "convert.c", "datalog.c", "fmi2.c", "fmi3.c", "fmu.c", "hash.c", "library.c",
    "logger.c", "profile.c", "solver.c", "thread.c",
)  # fmt: skip
#: fmu.h's binaries folders of the embedded FMUs on Linux (x86_64's, whatever the machine)
_FOLDERS = ('#   define FMU2_BINDIR      "linux64"', '#   define FMU3_BINDIR      "x86_64-linux"')


def container_library(platform: str) -> bytes:
    """The container library for ``platform`` (a Linux one of :data:`PLATFORMS`), compiled once;
    PlatformUnavailableError when zig or the sdist cannot be had."""
    from ..native import standard_headers
    from ..native.cache import compiled

    target = PLATFORMS[platform]
    pin = pins()["container"]
    what = f"the {platform} container library, from {pin['package']} {pin['version']}'s sources"
    command = [*compiler_command(target), "-shared", "-fPIC", "-O2", "-std=gnu2x", "-D_GNU_SOURCE", "-s", "-I."]
    original = _sources(pin, what)
    header = (original / "fmu.h").read_text()
    if not all(line in header for line in _FOLDERS):
        raise PlatformUnavailableError(
            f"{what}: its fmu.h names the binaries folders otherwise than {pin['version']}'s"
        )
    for line in _FOLDERS:
        header = header.replace(
            line, line.replace('"linux64"', f'"{target.fmi2}"').replace('"x86_64-linux"', f'"{platform}"')
        )
    with tempfile.TemporaryDirectory(prefix="wipfmu_container_src_") as tmp:
        changed = Path(tmp)
        (changed / "fmu.h").write_text(header)
        # what its CMake generates from git: the version is the pin's
        version = f'#ifndef VERSION_H\n#define VERSION_H\n#define VERSION_TAG "{pin["version"]}"\n#endif\n'
        (changed / "version.h").write_text(version)
        kept = [path for path in sorted(original.glob("*.[ch]")) if path.name != "fmu.h"]
        sources = [*kept, changed / "fmu.h", changed / "version.h", *sorted(standard_headers().glob("fmi[23]*.h"))]
        built = [*command, "-o", "container.so", *UNITS, *target.libraries, "-lm"]
        return compiled(f"container-{platform}", built, sources, "container.so", env=zig_environment()).read_bytes()


def _sources(pin: dict, what: str) -> Path:
    """The sdist's container/*.c and *.h, unpacked once into the user's cache (the sdist checked first)."""
    from ..files import move_made_folder, private_folder, user_cache_folder
    from ..native.interpreters import sdist

    folder = user_cache_folder("build", "container-sources") / f"{pin['version']}-{pin['sha256'][:16]}"
    if (folder / "container.c").is_file():
        return folder
    with private_folder(folder) as tmp:
        unpacked = tmp / "sources"
        unpacked.mkdir()
        with tarfile.open(fileobj=io.BytesIO(sdist(pin, tmp / "downloads", what)), mode="r:gz") as archive:
            for member in archive.getmembers():
                parts = member.name.split("/")
                if len(parts) == 3 and parts[1] == "container" and parts[2].endswith((".c", ".h")) and member.isfile():
                    extracted = archive.extractfile(member)
                    if extracted is not None:
                        (unpacked / parts[2]).write_bytes(extracted.read())
        move_made_folder(unpacked, folder, folder / "container.c")
    return folder
