"""RangeNet++'s KNN post-processing (pcss.range.postprocess) against a plain per-point loop."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from pcss.range.postprocess import inverse_gaussian, knn_refine
from pcss.range.projection import PixelMap, SphericalProjection


def loop_refine(range_image, label_image, pm: PixelMap, point_range, n_classes, k, window, sigma, cutoff):
    """The vote written out point by point (module docstring of pcss.range.postprocess)."""
    half = window // 2
    g = np.array([[np.exp(-(dy * dy + dx * dx) / (2 * sigma * sigma)) for dx in range(-half, half + 1)]
                  for dy in range(-half, half + 1)])
    weight = 1 - g / g.sum()
    filled = pm.mask() & (label_image >= 0)
    out = np.full(pm.n_points, -1, np.int64)
    for i in range(pm.n_points):
        r, c = pm.rows[i], pm.cols[i]
        if r < 0:
            continue
        candidates = []
        for dy in range(-half, half + 1):
            for dx in range(-half, half + 1):
                y, x = r + dy, c + dx
                if not (0 <= y < pm.height and 0 <= x < pm.width) or not filled[y, x]:
                    continue
                d = 0.0 if dy == dx == 0 else abs(range_image[y, x] - point_range[i])
                candidates.append((d * weight[dy + half, dx + half], int(label_image[y, x])))
        candidates.sort(key=lambda t: t[0])
        votes = [lab for d, lab in candidates[:k] if d <= cutoff]
        if votes:
            counts = np.bincount(votes, minlength=n_classes)
            out[i] = int(np.argmax(counts))                      # ties: the lowest class
    return out


def random_case(seed=0, H=8, W=16, n=600, n_classes=4):
    rng = np.random.default_rng(seed)
    rows = rng.integers(0, H, n)
    cols = rng.integers(0, W, n)
    rows[:20] = cols[:20] = -1                                   # points without a pixel
    ranges = rng.uniform(1.0, 4.0, n)
    pm = PixelMap.from_pixels(rows, cols, ranges, H, W)
    range_image = pm.image(ranges, fill=-1.0)
    labels = rng.integers(0, n_classes, (H, W))
    labels[~pm.mask()] = -1
    labels[rng.random((H, W)) < 0.1] = -1                        # filled but unlabelled pixels
    return pm, range_image, labels, ranges, n_classes


@pytest.mark.parametrize("k, window, cutoff", [(5, 5, 1.0), (3, 3, 0.5), (7, 5, 10.0)])
def test_knn_equals_the_per_point_loop(k, window, cutoff):
    pm, rimg, labels, ranges, n = random_case()
    got = knn_refine(rimg, labels, pm, ranges, n, k=k, window=window, sigma=1.0, cutoff=cutoff)
    want = loop_refine(rimg, labels, pm, ranges, n, k, window, 1.0, cutoff)
    assert got.dtype == np.int64 and np.array_equal(got, want)
    assert np.all(got[:20] == -1)
    assert np.array_equal(knn_refine(rimg, labels, pm, ranges, n, k=k, window=window, cutoff=cutoff, chunk=7), got)


def test_knn_changes_nothing_where_all_neighbours_agree():
    pm, rimg, _, ranges, n = random_case(seed=1)
    labels = np.where(pm.mask(), 2, -1)
    got = knn_refine(rimg, labels, pm, ranges, n)
    assert np.array_equal(got, pm.back_project(labels))


def test_a_hidden_point_takes_the_label_of_its_own_surface():
    # a wall 20 m away (class 1) with a post 5 m away (class 0) in front of one pixel; a wall
    # point hidden behind the post gets the post's label from its pixel, and its own from the vote
    H, W = 5, 9
    rows, cols = np.meshgrid(np.arange(H), np.arange(W), indexing="ij")
    rows, cols = rows.ravel(), cols.ravel()
    ranges = np.full(rows.size, 20.0)
    post = (rows == 2) & (cols == 4)
    ranges[post] = 5.0
    rows, cols, ranges = np.r_[rows, 2], np.r_[cols, 4], np.r_[ranges, 20.1]   # the hidden point
    pm = PixelMap.from_pixels(rows, cols, ranges, H, W)
    labels = np.where(pm.image(ranges) < 10, 0, 1)               # the winners' classes
    assert pm.back_project(labels)[-1] == 0
    refined = knn_refine(pm.image(ranges, fill=-1.0), labels, pm, ranges, 2)
    assert refined[-1] == 1 and refined[np.flatnonzero(post)[0]] == 0
    assert np.all(refined[:-1][~post] == 1)


def test_tensors_in_give_tensors_out_and_the_checks():
    pm, rimg, labels, ranges, n = random_case(seed=2)
    want = knn_refine(rimg, labels, pm, ranges, n)
    devices = ["cpu"] + (["cuda"] if torch.cuda.is_available() else [])
    for device in devices:
        got = knn_refine(torch.as_tensor(rimg, device=device), torch.as_tensor(labels, device=device), pm,
                         torch.as_tensor(ranges, device=device), n)
        assert isinstance(got, torch.Tensor) and got.device.type == device
        assert np.array_equal(got.cpu().numpy(), want)
    with pytest.raises(ValueError, match="odd"):
        knn_refine(rimg, labels, pm, ranges, n, window=4)
    with pytest.raises(ValueError, match="n_classes"):
        knn_refine(rimg, labels, pm, ranges, 2)
    w = inverse_gaussian(5, 1.0)
    assert w.shape == (25,) and w[12] == w.min() and abs((1 - w).sum() - 1) < 1e-12


def test_knn_on_the_real_frame_mends_hidden_points(shared_data):
    """With the true labels as the 'prediction', the vote gives hidden points their own class
    more often than their pixel does (SemanticKITTI 00/000000 at 64 x 512)."""
    from pcss.datasets.convert import apply_class_map
    from pcss.datasets.registry import load_dataset
    from pcss.io.kitti import read_kitti

    ds = load_dataset("semantickitti_sample")
    scan = read_kitti(shared_data / "scans" / "semantickitti" / "00" / "velodyne" / "000000.bin")
    xyz = np.column_stack([scan.column(c).to_numpy() for c in "xyz"])
    truth = apply_class_map(scan.column("label").to_numpy(), ds.class_map())
    pm = SphericalProjection(64, 512).project(xyz)
    r = np.linalg.norm(xyz, axis=1)
    labels = pm.image(truth, fill=-1)
    plain = pm.back_project(labels)
    refined = knn_refine(pm.image(r, fill=-1.0), labels, pm, r, len(ds.class_map().names))
    hidden = ~pm.is_winner() & (truth >= 0)
    a, b = np.mean(plain[hidden] == truth[hidden]), np.mean(refined[hidden] == truth[hidden])
    print(f"\nhidden points with their own class: pixel {a:.3f}, KNN {b:.3f}")
    assert b > a
