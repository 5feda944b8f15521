"""Rasterise the real outdoor lidar map (hdl_localization's map2.pcd) into the
bundled 0.2 m height map `hdl_map2.npy`: mean point height per cell (the
paper's choice), NaN where no point fell. Rows run along +y (row 0 = lowest y),
as in nav_msgs/OccupancyGrid. Usage: python3 make_hdl_map2.py PCD OUT.npy"""
import sys

import numpy as np


def read_pcd_xyz(path):
    with open(path, "rb") as f:
        header = {}
        while True:
            line = f.readline().decode("ascii").strip()
            key, _, value = line.partition(" ")
            header[key] = value.split()
            if key == "DATA":
                break
        if header["DATA"][0] != "binary":
            raise SystemExit("only binary PCD is supported")
        fields = header["FIELDS"]
        sizes = [int(s) for s in header["SIZE"]]
        types = header["TYPE"]
        n = int(header["POINTS"][0])
        dtype = np.dtype([(name, {"F": "f", "U": "u", "I": "i"}[t] + str(s))
                          for name, s, t in zip(fields, sizes, types)])
        data = np.frombuffer(f.read(n * dtype.itemsize), dtype=dtype, count=n)
    return np.stack([data["x"], data["y"], data["z"]], axis=1).astype(np.float64)


def main():
    pcd, out = sys.argv[1], sys.argv[2]
    res = 0.2
    xyz = read_pcd_xyz(pcd)
    xyz = xyz[np.isfinite(xyz).all(axis=1)]
    x0, y0 = np.floor(xyz[:, 0].min() / res) * res, np.floor(xyz[:, 1].min() / res) * res
    cols = int(np.floor((xyz[:, 0].max() - x0) / res)) + 1
    rows = int(np.floor((xyz[:, 1].max() - y0) / res)) + 1
    c = np.floor((xyz[:, 0] - x0) / res).astype(int)
    r = np.floor((xyz[:, 1] - y0) / res).astype(int)
    idx = r * cols + c
    total = np.bincount(idx, weights=xyz[:, 2], minlength=rows * cols)
    count = np.bincount(idx, minlength=rows * cols)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(count > 0, total / np.maximum(count, 1), np.nan)
    heights = mean.reshape(rows, cols).astype(np.float32)
    np.save(out, heights)
    print(f"{rows} x {cols} cells at {res} m, origin ({x0:.2f}, {y0:.2f}), "
          f"{np.isfinite(heights).mean() * 100:.1f}% with ground")


if __name__ == "__main__":
    main()
