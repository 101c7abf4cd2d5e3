"""Write a synthetic n x n GeoTIFF DEM and a one-drone scene on it (the "Large terrain" figures).

    .venv/bin/python docs/perf/make_dem.py /tmp/dem --size 1024      # dem.tif + dem.toml
    .venv/bin/python docs/perf/make_dem.py /tmp/dem --wall           # plus a wall to fly round

The DEM: 256 m square in UTM zone 33N (EPSG:32633), pixel centres from (0, 0) to (256, 256),
1..13 m of smooth random relief (seeded); the scene's footprint comes from the file's transform.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import rasterio
from rasterio.transform import Affine

SCENE = """version = 1
name = "dem-{n}"
description = "{n} x {n} DEM from a GeoTIFF in a projected metre CRS"

[world]
dimensions = 3
bounds = [[0, 0, 0], [256, 256, 64]]

[spec]
formula = "F visible(x, R)"

[[robots]]
name = "x"
start = [20, 20, 40]
radius = 0.2

[[regions]]
name = "R"
min = [200, 200, 20]
max = [210, 210, 30]

[[obstacles]]
type = "heightmap"
file = "dem.tif"
"""

WALL = """
[[obstacles]]                      # a wall between the start and R: the drone must fly round it
type = "box"
min = [100, 0, 0]
max = [104, 200, 64]
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--wall", action="store_true", help="add a wall the drone must fly round")
    ns = ap.parse_args()
    n, side = ns.size, 256.0
    rng = np.random.default_rng(0)
    X, Y = np.meshgrid(np.linspace(0, side, n), np.linspace(0, side, n))
    h = np.zeros_like(X)
    for _ in range(6):
        kx, ky = rng.uniform(-1, 1, 2) * (2 * np.pi / rng.uniform(side / 8, side / 2))
        h += rng.uniform(0.5, 1) * np.sin(kx * X + ky * Y + rng.uniform(0, 6.3))
    h = (h - h.min()) / np.ptp(h) * 12 + 1  # row j at y = j d (south first)
    d = side / (n - 1)
    ns.out.mkdir(parents=True, exist_ok=True)
    with rasterio.open(
        ns.out / "dem.tif", "w", driver="GTiff", height=n, width=n, count=1, dtype="float32",
        crs="EPSG:32633", transform=Affine(d, 0, -d / 2, 0, -d, side + d / 2),
    ) as dst:
        dst.write(h[::-1].astype(np.float32), 1)  # file row 0 = north
    (ns.out / "dem.toml").write_text(SCENE.format(n=n) + (WALL if ns.wall else ""))
    print(f"wrote {ns.out / 'dem.tif'} and {ns.out / 'dem.toml'}")


if __name__ == "__main__":
    main()
