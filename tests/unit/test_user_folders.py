"""This user's folders under the shared temporary folder (files.private_user_folder, where a
worker unpacks a sweep's parcels): made 0700, and refused when another user made them first or
when a link stands in their place."""

from __future__ import annotations

import os
import stat
import tempfile

import pytest

from wip_fmu.files import OutputError, private_user_folder
from wip_fmu.study.parcel import root


@pytest.fixture
def shared(tmp_path, monkeypatch):
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    return tmp_path / f"wip-fmu-{os.getuid()}"


def mode(path) -> int:
    return stat.S_IMODE(os.lstat(path).st_mode)


def test_each_level_is_made_private(shared):
    folder = private_user_folder("parcels", "inner")
    assert folder == shared / "parcels" / "inner" and root() == shared / "parcels"
    assert [mode(p) for p in (shared, shared / "parcels", folder)] == [0o700] * 3


def test_an_own_folder_left_open_is_closed(shared):
    (shared / "parcels").mkdir(parents=True)
    os.chmod(shared, 0o755)
    os.chmod(shared / "parcels", 0o777)
    private_user_folder("parcels")
    assert mode(shared) == 0o700 and mode(shared / "parcels") == 0o700


@pytest.mark.skipif(os.getuid() != 0, reason="making a folder of another user's needs root")
@pytest.mark.parametrize("level", ["top", "parcels"])
def test_a_folder_another_user_made_is_refused(shared, level):
    target = shared if level == "top" else shared / "parcels"
    target.mkdir(parents=True, mode=0o777)
    os.chown(target, 12345, 12345)
    with pytest.raises(OutputError, match="owned by uid 12345"):
        private_user_folder("parcels")


def test_a_link_in_its_place_is_refused(shared, tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    shared.symlink_to(elsewhere)
    with pytest.raises(OutputError, match="not a folder of this user's"):
        private_user_folder("parcels")
    assert list(elsewhere.iterdir()) == []
