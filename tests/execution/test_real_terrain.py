"""Real-data terrain through the installed command: GeoTIFF and .npy heightmaps, the survey
command, and bad real data (one line, exit 2)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import rasterio
from rasterio.transform import Affine

from planner.scene import load_scene
from planner.world.terrain import build_heightfields
from tests.paths import HANG_S

EXE = str(Path(sys.executable).with_name("parkrangers"))
PREFIX = "parkrangers: error: "

SCENE = """version = 1
name = "ridge"

[world]
dimensions = 3
bounds = [[{x0}, {y0}, 0], [{x1}, {y1}, 8]]

[spec]
formula = "G !visible(x, R) & F visible(x, G)"

[planner]
max_depth = 4

[[robots]]
name = "x"
start = [{sx}, {sy}, 5]
radius = 0.1

[[regions]]
name = "R"
min = [{rx0}, {ry0}, 0]
max = [{rx1}, {ry1}, 1]

[[regions]]
name = "G"
min = [{gx0}, {gy0}, 0.5]
max = [{gx1}, {gy1}, 1.5]

[[obstacles]]
type = "heightmap"
{terrain}
"""


def _ridge(n: int = 33, side: float = 16.0) -> np.ndarray:
    """(n, n) heights, row j at y = j * side / (n - 1): a 4 m ridge along y = 8."""
    xs = np.linspace(0.0, side, n)
    X, Y = np.meshgrid(xs, xs)
    return 4.0 * np.exp(-(((Y - 8.0) / 2.0) ** 2)) * (1.0 + 0.1 * np.sin(X / 3.0))


def _tif(
    path: Path,
    rows_north_first: np.ndarray,
    *,
    x0: float,
    ytop: float,
    d: float,
    crs="EPSG:32633",
    nodata=None,
    dtype="float64",
) -> None:
    ny, nx = rows_north_first.shape
    with rasterio.open(
        path,
        "w",
        driver="GTiff",
        height=ny,
        width=nx,
        count=1,
        dtype=dtype,
        crs=crs,
        transform=Affine(d, 0.0, x0, 0.0, -d, ytop),
        nodata=nodata,
    ) as dst:
        dst.write(rows_north_first.astype(dtype), 1)


def _scene(tmp: Path, terrain: str, *, ox: float = 0.0, oy: float = 0.0) -> Path:
    p = tmp / "scene.toml"
    p.write_text(
        SCENE.format(
            x0=ox,
            y0=oy,
            x1=ox + 16,
            y1=oy + 16,
            sx=ox + 8,
            sy=oy + 2,
            rx0=ox + 2,
            ry0=oy + 12,
            rx1=ox + 6,
            ry1=oy + 15,
            gx0=ox + 10,
            gy0=oy + 2,
            gx1=ox + 12,
            gy1=oy + 4,
            terrain=terrain,
        )
    )
    return p


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([EXE, *args], cwd=cwd, capture_output=True, text=True, timeout=HANG_S)


def _plan_check_fly(tmp: Path, scene: Path) -> None:
    p = _cli("validate", str(scene), cwd=tmp)
    assert p.returncode == 0, p.stderr
    assert "obstacles: 1 (heightmap 1)" in p.stdout
    p = _cli("plan", str(scene), "--out", "plan.json", cwd=tmp)
    assert p.returncode == 0, p.stderr
    p = _cli("check", str(scene), "plan.json", cwd=tmp)
    assert p.returncode == 0 and p.stdout.startswith("valid"), p.stdout + p.stderr
    p = _cli(
        "run",
        str(scene),
        "--plan",
        "plan.json",
        "--record",
        "r.rrd",
        "--report",
        "r.json",
        "--plot",
        "r.png",
        cwd=tmp,
    )
    assert p.returncode == 0, p.stdout + p.stderr
    assert "verdict: SATISFIED" in p.stdout
    assert json.loads((tmp / "r.json").read_text())["verdict"] == "SATISFIED"


@pytest.mark.slow  # four CLI processes, one flight (~15 s idle): the acceptance path
def test_geotiff_terrain_footprint_from_its_transform_validates_plans_checks_and_flies(tmp_path):
    h = _ridge()
    d = 0.5  # 33 pixel centres 0.5 m apart span 16 m; the world sits at a UTM-like origin
    ox, oy = 500000.0, 4000000.0
    _tif(tmp_path / "ridge.tif", h[::-1], x0=ox - d / 2, ytop=oy + 16 + d / 2, d=d)
    scene = _scene(tmp_path, 'file = "ridge.tif"', ox=ox, oy=oy)
    loaded = load_scene(scene)
    (obs,) = loaded.obstacles
    assert obs.footprint.lo == (ox, oy) and obs.footprint.hi == (ox + 16, oy + 16)
    hf = build_heightfields(loaded)[0]
    # file row r, column c is the pixel centre x = ox + c d, y = (oy + 16) - r d
    file_rows = h[::-1]
    for r, c in ((0, 0), (0, 32), (32, 0), (5, 17), (16, 9)):
        assert hf.height_at_point(ox + c * d, oy + 16 - r * d) == pytest.approx(
            file_rows[r, c], abs=1e-9
        )
    # inside a grid square, on its (i, j)-(i+1, j+1) diagonal: the mean of the two ends
    i, j = 7, 20
    mid = hf.height_at_point(ox + (i + 0.5) * d, oy + (j + 0.5) * d)
    assert mid == pytest.approx((h[j, i] + h[j + 1, i + 1]) / 2, abs=1e-9)
    _plan_check_fly(tmp_path, scene)


@pytest.mark.slow  # four CLI processes, one flight (~15 s idle): the acceptance path
def test_npy_terrain_validates_plans_checks_and_flies(tmp_path):
    h = _ridge()
    np.save(tmp_path / "ridge.npy", h)
    scene = _scene(tmp_path, 'min = [0, 0]\nmax = [16, 16]\nfile = "ridge.npy"')
    hf = build_heightfields(load_scene(scene))[0]
    for j, i in ((0, 0), (32, 32), (16, 3), (9, 30)):  # row j at y = j * 0.5
        assert hf.height_at_point(i * 0.5, j * 0.5) == pytest.approx(h[j, i], abs=1e-12)
    _plan_check_fly(tmp_path, scene)


def test_geotiff_min_max_override_the_transform(tmp_path):
    h = _ridge(9)
    _tif(tmp_path / "t.tif", h[::-1], x0=0.0, ytop=1.0, d=0.1, crs="EPSG:4326")  # degrees
    scene = _scene(tmp_path, 'min = [0, 0]\nmax = [16, 16]\nfile = "t.tif"')
    hf = build_heightfields(load_scene(scene))[0]
    assert (hf.dx, hf.dy) == (2.0, 2.0)
    assert hf.height_at_point(4.0, 14.0) == h[7, 2]


def _bad(tmp: Path, *args: str) -> str:
    p = _cli(*args, cwd=tmp)
    assert p.returncode == 2, p.stdout + p.stderr
    assert p.stdout == "" and "Traceback" not in p.stderr
    lines = p.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(PREFIX), p.stderr
    return lines[0]


def test_dem_with_nodata_is_one_line_naming_the_file(tmp_path):
    h = _ridge(9)[::-1].copy()
    h[2, 5] = -9999.0
    _tif(tmp_path / "holes.tif", h, x0=-1.0, ytop=17.0, d=2.0, nodata=-9999.0)
    line = _bad(tmp_path, "validate", str(_scene(tmp_path, 'file = "holes.tif"')))
    assert "scene.toml: obstacles[0].file: " in line and "holes.tif" in line
    assert "1 nodata (-9999) or non-finite" in line and "row 2, column 5" in line


def test_npy_with_nan_is_one_line(tmp_path):
    h = _ridge(9)
    h[4, 4] = np.nan
    np.save(tmp_path / "nan.npy", h)
    line = _bad(
        tmp_path,
        "validate",
        str(_scene(tmp_path, 'min = [0, 0]\nmax = [16, 16]\nfile = "nan.npy"')),
    )
    assert "obstacles[0].file: " in line and "nan.npy" in line and "row 4, column 4" in line


@pytest.mark.parametrize(
    "crs, needle",
    [("EPSG:4326", "geographic CRS (degrees)"), (None, "has no CRS"), ("EPSG:2264", "not metres")],
)
def test_dem_without_metre_crs_and_no_footprint_is_one_line(tmp_path, crs, needle):
    _tif(tmp_path / "deg.tif", _ridge(9)[::-1], x0=-1.0, ytop=17.0, d=2.0, crs=crs)
    line = _bad(tmp_path, "validate", str(_scene(tmp_path, 'file = "deg.tif"')))
    assert "scene.toml: obstacles[0].min: missing, and 'deg.tif' " in line and needle in line
    assert "give min and max" in line


def test_npy_needs_min_and_max(tmp_path):
    np.save(tmp_path / "h.npy", _ridge(9))
    line = _bad(tmp_path, "validate", str(_scene(tmp_path, 'file = "h.npy"')))
    assert line.endswith("obstacles[0].min: missing (required)")


# -- survey -------------------------------------------------------------------------------------


def _farm_dem(tmp: Path) -> Path:
    n, side = 65, 128.0
    xs = np.linspace(0, side, n)
    X, Y = np.meshgrid(xs, xs)
    h = 100 + 6 * np.sin(X / 20) * np.cos(Y / 25)
    d = side / (n - 1)
    _tif(tmp / "farm.tif", h[::-1], x0=-d / 2, ytop=side + d / 2, d=d, dtype="float32")
    return tmp / "farm.tif"


def test_survey_writes_a_scene_with_five_regions_per_turbine_on_the_terrain(tmp_path):
    dem = _farm_dem(tmp_path)
    (tmp_path / "t.csv").write_text(
        "x,y,hub_height,rotor_radius,yaw_deg\n40,40,22,8,10\n90,80,24,8,-15\n"
    )
    (tmp_path / "out").mkdir()
    p = _cli("survey", str(dem), "t.csv", "--out", "out/farm.toml", "--drones", "3", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    scene = load_scene(tmp_path / "out" / "farm.toml")
    assert scene.obstacles[0].source == "../farm.tif"
    names = [g.name for g in scene.regions]
    assert names == [
        f"t{k:02d}_{s}" for k in (1, 2) for s in ("front", "back", "left", "right", "base")
    ]
    assert [r.name for r in scene.robots] == ["x", "y", "z"]
    assert scene.spec.formula.startswith(
        "F ((visible(x, t01_front) | visible(y, t01_front) | visible(z, t01_front)) & "
    )
    # base z: the lowest terrain under the tower (radius 1.2), sunk 0.5 m: by hand from the grid
    hf = build_heightfields(scene)[0]
    for t, (x, y) in zip(scene.obstacles[1:], ((40, 40), (90, 80))):
        i0, i1 = int((x - 1.2) // 2), int((x + 1.2) // 2) + 1
        j0, j1 = int((y - 1.2) // 2), int((y + 1.2) // 2) + 1
        low = hf.heights[j0 : j1 + 1, i0 : i1 + 1].min()
        assert t.position[:2] == (x, y) and t.position[2] == pytest.approx(low - 0.5, abs=0.006)
    # the regions surround the hub: front/back on the rotor axis, left/right across it
    t1 = scene.obstacles[1]
    hub = np.array(t1.position) + [0, 0, t1.hub_height]
    u = np.array([np.cos(np.radians(10)), np.sin(np.radians(10)), 0])
    v = np.array([-u[1], u[0], 0])
    centre = {g.name: (np.array(g.box.lo) + g.box.hi) / 2 for g in scene.regions}
    assert (centre["t01_front"] - hub) @ u > 4 and (
        centre["t01_back"] - hub
    ) @ u < -3
    assert (centre["t01_left"] - hub) @ v > 3 and (centre["t01_right"] - hub) @ v < -3
    assert abs((centre["t01_left"] - hub)[2]) < 1e-6
    base = centre["t01_base"]
    assert base[2] - 1.5 > hf.height_at_point(base[0], base[1])


def test_survey_bad_csv_and_turbine_off_the_terrain_are_one_line(tmp_path):
    dem = _farm_dem(tmp_path)
    (tmp_path / "nohub.csv").write_text("x,y,rotor_radius,yaw_deg\n40,40,8,0\n")
    line = _bad(tmp_path, "survey", str(dem), "nohub.csv", "--out", "s.toml")
    assert line.startswith(f"{PREFIX}nohub.csv: line 1: missing column 'hub_height'")
    (tmp_path / "off.csv").write_text(
        "x,y,hub_height,rotor_radius,yaw\n40,40,22,8,0\n125,60,22,8,0\n"
    )
    line = _bad(tmp_path, "survey", str(dem), "off.csv", "--out", "s.toml")
    assert line.startswith(
        f"{PREFIX}off.csv: line 3: x, y: turbine at (125, 60) is off the terrain"
    )
    (tmp_path / "nan.csv").write_text("x,y,hub_height,rotor_radius,yaw_deg\n40,40,abc,8,0\n")
    line = _bad(tmp_path, "survey", str(dem), "nan.csv", "--out", "s.toml")
    assert line == f"{PREFIX}nan.csv: line 2: hub_height: must be a number > 0, got 'abc'"
    assert not (tmp_path / "s.toml").exists()
