"""`wip-fmu plot` on tables it did not write: FMPy's CSV (every name quoted) of the plant alone
(names without a component: read as the plant's) and of the container of the loop
(component.variable names) give figures; a table with nothing the figures draw is one line, exit 2."""

from __future__ import annotations

from pathlib import Path

import pytest
from fmpy import simulate_fmu
from fmpy.util import write_csv

from wip_fmu.cli import main

ROOT = Path(__file__).parents[2]


def test_fmpys_csv_of_the_plant_alone_gives_figures(fmus, tmp_path, capsys):
    table = tmp_path / "plant.csv"
    write_csv(str(table), simulate_fmu(str(fmus["WipPlant"]), stop_time=0.5, output_interval=1e-3))
    assert table.read_text().startswith('"time","theta_w"')  # fmpy's own quoting, no component
    assert main(["plot", str(table), "-o", str(tmp_path / "figures")]) == 0
    drawn = {Path(line).name for line in capsys.readouterr().out.split()}
    assert {"overview.png", "figure5_angles.png"} <= drawn


@pytest.mark.slow
def test_fmpys_csv_of_the_container_gives_figures(fmus, tmp_path, capsys):
    from wip_fmu.interop.export import export_container
    from wip_fmu.scenario import bind, load

    setup = bind(load(ROOT / "scenarios" / "paper.toml").with_settings(step=1e-3, stop=0.5), fmus["WipPlant"].parent)
    container = export_container(setup, tmp_path / "loop.fmu")
    table = tmp_path / "loop.csv"
    write_csv(str(table), simulate_fmu(str(container), stop_time=0.5, output_interval=1e-3))
    assert main(["plot", str(table), "-o", str(tmp_path / "figures")]) == 0
    drawn = {Path(line).name for line in capsys.readouterr().out.split()}
    assert {"overview.png", "figure8_sliding.png"} <= drawn


def test_a_table_with_nothing_to_draw_is_one_line_and_exit_2(tmp_path, capsys):
    table = tmp_path / "other.csv"
    table.write_text("time,x\n0,1\n1,2\n")
    assert main(["plot", str(table), "-o", str(tmp_path / "figures")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{table}: nothing to draw" in err[0], err
