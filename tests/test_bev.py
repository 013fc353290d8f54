"""BEV density images as data and the bev_polar descriptor: the image layout, yaw invariance
on a real image, and clear errors for files that are not BEV images."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from seqlpd.data.bev import BEVFolder, read_bev
from seqlpd.errors import DataError
from seqlpd.plugins.registry import build

REAL = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "real_kitti" / "bev"


def _folder(tmp: Path, n: int = 3, size: int = 151) -> Path:
    from PIL import Image

    (tmp / "imgs").mkdir(parents=True)
    for i in range(n):
        img = np.zeros((size, size), np.uint8)
        img[75 - 10, 75] = 255          # a cell 4 m ahead (x = +4 m)
        img[75, 75 - 5 - i] = 128       # one 2 m+ to the left (y > 0)
        Image.fromarray(img).save(tmp / "imgs" / f"{i:06d}.png")
    np.savetxt(tmp / "poses.txt", np.tile(np.eye(4)[:3].ravel(), (n, 1)))
    return tmp


def test_images_become_flat_pseudo_scans_in_the_documented_layout(tmp_path: Path) -> None:
    ds = BEVFolder(path=str(_folder(tmp_path)))
    pts = ds[0].points
    assert len(ds) == 3 and pts.shape == (2, 4)
    ahead = pts[np.argmax(pts[:, 3])]
    assert ahead[0] == pytest.approx(4.2) and abs(ahead[1]) < 0.3 and ahead[3] == 1.0
    left = pts[np.argmin(pts[:, 3])]
    assert left[1] > 2.0 and abs(left[0]) < 0.3


def test_wrong_images_are_named_errors(tmp_path: Path) -> None:
    bad = _folder(tmp_path / "small", size=100)
    with pytest.raises(DataError, match=r"000000\.png.*100 x 100.*151 x 151"):
        BEVFolder(path=str(bad))[0]
    junk = tmp_path / "junk.png"
    junk.write_bytes(b"not an image")
    with pytest.raises(DataError, match=r"junk\.png.*not a readable PNG"):
        read_bev(junk)
    from PIL import Image

    jpg = tmp_path / "img.png"
    Image.fromarray(np.zeros((151, 151), np.uint8)).save(jpg, format="JPEG")
    with pytest.raises(DataError, match="JPEG image; BEV images must be PNG"):
        read_bev(jpg)
    short = _folder(tmp_path / "short")
    np.savetxt(short / "poses.txt", np.tile(np.eye(4)[:3].ravel(), (2, 1)))
    with pytest.raises(DataError, match="3 images but 2 poses"):
        BEVFolder(path=str(short))


def test_bev_polar_is_yaw_invariant_on_a_real_image() -> None:
    if not (REAL / "00").is_dir():
        pytest.skip(f"real BEV images not found: {REAL / '00'}")
    ds = build("dataset", "bev_images", path=str(REAL / "00"))
    pts = ds[0].points
    turned = pts.copy()
    turned[:, :2] = pts[:, :2] @ np.array([[-1.0, 0.0], [0.0, -1.0]], np.float32).T
    d = build("descriptor", "bev_polar", weight="intensity")
    a, b, far = d.describe([pts, turned, ds[2000].points])
    assert np.linalg.norm(a - b) < 0.02 * np.linalg.norm(a)
    assert np.linalg.norm(a - far) > 5 * np.linalg.norm(a - b)
