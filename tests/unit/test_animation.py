"""`wip-fmu animate`: frames at the right times, the picture a function of the state, clear errors."""

import math

import numpy as np
import pytest
from PIL import Image

from wip_fmu.cli import main
from wip_fmu.cosim import row_store
from wip_fmu.cosim.row_store import Table
from wip_fmu.results.animation import FPS, Drawing, Frames, frame_times, sample


def ride(stop: float = 2.0, step: float = 1e-3) -> Table:
    """A made-up ride: the wheel rolling on, the body rocking, torques that change."""
    t = np.arange(round(stop / step) + 1) * step
    columns = {
        "time": t,
        "plant.theta_w": 3.0 * t,
        "plant.theta_b": 0.2 * np.sin(5 * t),
        "controller.u": 50 * np.cos(3 * t),
        "plant.tau_ex": 20 * np.sin(2 * t),
    }
    return Table(list(columns), [np.column_stack(list(columns.values()))])


def write_csv(path, table: Table) -> None:
    from wip_fmu.results import store

    with open(path, "wb") as file:
        store.write_csv(file, table)


@pytest.mark.parametrize(
    ("stop", "speed", "frames"), [(2.0, 1.0, 51), (2.0, 2.0, 26), (2.0, 0.5, 101), (2.01, 1.0, 52)]
)
def test_the_frame_count_follows_the_run_and_the_speed(stop, speed, frames):
    times = frame_times(0.0, stop, speed)
    assert len(times) == frames and times[-1] == pytest.approx(stop)
    np.testing.assert_allclose(np.diff(times)[: frames - 2], speed / FPS)


def test_the_animation_file_has_one_frame_per_frame_time(tmp_path):
    write_csv(tmp_path / "results.csv", ride())
    assert main(["animate", str(tmp_path / "results.csv"), "--speed", "2"]) == 0
    with Image.open(tmp_path / "animation.gif") as gif:
        assert gif.n_frames == 26 and gif.info["duration"] == 1000 / FPS


def test_frames_read_in_chunks_are_the_table_interpolated(monkeypatch):
    monkeypatch.setattr(row_store, "MEMORY_ROWS", 97)  # frames fall between chunks
    table = ride(step=7e-3)
    frames = sample(table, "ride", speed=0.3)
    t = table["time"]
    np.testing.assert_allclose(frames.theta_b, np.interp(frames.time, t, table["plant.theta_b"]), rtol=0, atol=1e-15)
    np.testing.assert_allclose(frames.torques["plant.tau_ex"], np.interp(frames.time, t, table["plant.tau_ex"]))
    assert not frames.on_ground.any() and sample(table, "ride", fell=True).on_ground.tolist()[-2:] == [False, True]


def picture(theta_w: float, theta_b: float = 0.1) -> np.ndarray:
    frames = Frames(
        np.array([1.0]), np.array([theta_w]), np.array([theta_b]), {"controller.u": np.array([10.0])}, np.array([False])
    )
    return Drawing(frames, r=0.203, l=0.87).pixels(0)


def test_a_wheel_turned_a_whole_turn_draws_the_same_picture():
    assert np.array_equal(picture(0.0), picture(2 * math.pi))
    assert np.array_equal(picture(1.0), picture(1.0 + 2 * math.pi))
    assert not np.array_equal(picture(0.0), picture(math.pi / 4))  # an eighth of a turn shows
    assert not np.array_equal(picture(0.0), picture(0.0, theta_b=0.3))


def test_a_missing_column_is_one_clear_error(tmp_path, capsys):
    table = ride()
    write_csv(tmp_path / "results.csv", Table(["time", "plant.theta_w"], [table.blocks[0][:, :2]]))
    assert main(["animate", str(tmp_path / "results.csv")]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (
        f"wip-fmu animate: {tmp_path / 'results.csv'}: no column plant.theta_b "
        "(an animation needs time, plant.theta_w, plant.theta_b)"
    )
    assert not (tmp_path / "animation.gif").exists()


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["-o", "x.avi"], "must end in .gif or .mp4"),
        (["--speed", "0"], "--speed: must be a number > 0"),
        (["--speed", "nan"], "--speed: must be a number > 0"),
        (["--speed", "1e-6"], "more than 20000"),
    ],
)
def test_a_bad_request_is_one_clear_error(tmp_path, capsys, arguments, message):
    write_csv(tmp_path / "results.csv", ride())
    arguments = [a if a != "x.avi" else str(tmp_path / a) for a in arguments]
    assert main(["animate", str(tmp_path / "results.csv"), *arguments]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results.csv"]


def test_an_mp4_without_ffmpeg_says_so(tmp_path, capsys):
    from matplotlib import animation

    if animation.writers.is_available("ffmpeg"):
        pytest.skip("ffmpeg is installed here")
    write_csv(tmp_path / "results.csv", ride(0.2))
    assert main(["animate", str(tmp_path / "results.csv"), "-o", str(tmp_path / "ride.mp4")]) == 2
    assert "needs ffmpeg, which is not installed" in capsys.readouterr().err


def test_drawing_reports_each_frame_to_a_progress_function(tmp_path):
    from wip_fmu.results.animation import geometry, sample, write
    from wip_fmu.results.store import read_table

    write_csv(tmp_path / "results.csv", ride())
    frames = sample(read_table(tmp_path / "results.csv"), "results.csv", 2.0)
    counted: list[int] = []
    write(frames, tmp_path / "a.gif", *geometry(None), progress=counted.append)
    assert len(counted) == len(frames) == 26 and set(counted) == {1}


def test_the_ground_contact_column_the_template_names_is_held_not_interpolated():
    """A contact that turns 1 at 1.2 s: every frame from its row on is on the ground, none before;
    a table read without the column's name draws none."""
    base = ride()
    t = base["time"]
    contact = np.where(t >= 1.2, 1.0, 0.0)
    table = Table(
        [*base.columns, "plant.ground_contact"], [np.column_stack([base[c] for c in base.columns] + [contact])]
    )
    frames = sample(table, "ride", speed=0.5, ground="plant.ground_contact")
    assert frames.on_ground.tolist() == (frames.time >= 1.2 - 1e-12).tolist() and frames.on_ground.any()
    assert not sample(table, "ride", speed=0.5).on_ground.any()
