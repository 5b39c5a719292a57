"""The one rule for an FMU archive's entries: reproducible (sorted, dated 1980-01-01, fixed modes),
deflated at level 6 (level 9 takes 4x the time for 1 % less); and an archive made of entries
compressed once (a template: the interpreter every FMU carries) and entries of its own."""

from __future__ import annotations

import shutil
import zipfile
from pathlib import Path

DATE = (1980, 1, 1, 0, 0, 0)


def add_entries(archive: zipfile.ZipFile, entries: dict[str, bytes]) -> None:
    """Write ``entries`` (name -> content) into ``archive``, sorted by name."""
    for name in sorted(entries):
        info = zipfile.ZipInfo(name, date_time=DATE)
        info.compress_type = zipfile.ZIP_DEFLATED
        executable = name.startswith("binaries/") or name.endswith(".so") or ".so." in name
        info.external_attr = (0o755 if executable else 0o644) << 16
        archive.writestr(info, entries[name], compresslevel=6)


def write(target: Path, entries: dict[str, bytes], template: Path | None = None) -> None:
    """``target`` (a new file) holding ``template``'s entries as they are compressed there, then
    ``entries`` but for the names the template has."""
    if template is None:
        with zipfile.ZipFile(target, "w") as archive:
            add_entries(archive, entries)
        return
    shutil.copyfile(template, target)
    with zipfile.ZipFile(target, "a") as archive:
        held = set(archive.namelist())
        add_entries(archive, {name: data for name, data in entries.items() if name not in held})
