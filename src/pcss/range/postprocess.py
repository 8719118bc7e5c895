"""RangeNet++'s KNN post-processing: each point votes among the nearest points in range of the
window around its pixel (Milioto et al. 2019; PRBonn/lidar-bonnetal ``postproc/KNN.py``).

Back-projection gives every point its pixel's prediction, so points hidden behind a pixel's
winner (and points at depth edges) take a label that belongs to another surface. For each point:

1. take the ``window`` x ``window`` pixels around its pixel (the range image of the winners);
2. distance of each to the point: |r_pixel - r_point|, weighted by an inverted Gaussian of the
   window offset, 1 - g(dy, dx) with g a Gaussian of ``sigma`` pixels normalised to sum 1 over
   the window (so the ranking favours near pixels); the centre pixel is the point itself
   (its own range: distance 0);
3. keep the ``k`` smallest weighted distances, drop those above ``cutoff`` (metres);
4. the point's label is the most frequent predicted label among them (ties: the lowest class).

Where this differs from the reference: empty pixels, pixels without a label (< 0) and pixels
beyond the image border are never candidates (the reference pads the range image with 0, i.e.
a pixel 0 m away, and lets empty pixels, -1, win votes it then discards); the reference also
discards votes for class 0 ("unlabeled" in SemanticKITTI's learning map), whereas here every
class 0..n_classes-1 is a class and -1 is the no-label value. A point with no vote left (its
pixel unlabelled and no neighbour within the cutoff) and a point without a pixel get -1. The
window does not wrap around the image's left and right edges (as the reference).

Batched over chunks of points with ``torch.nn.functional.unfold`` (memory: about
window^2 x chunk x 16 bytes), on the device of the range image when it is a tensor (CPU or
CUDA), unlike the reference's one unbatched pass.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

CHUNK = 1 << 16   # points per batch


def inverse_gaussian(window: int, sigma: float) -> torch.Tensor:
    """(window * window,) 1 - g over the window's offsets in row-major order (unfold's)."""
    half = (window - 1) / 2.0
    d = torch.arange(window, dtype=torch.float64) - half
    g = torch.exp(-(d[:, None] ** 2 + d[None, :] ** 2) / (2.0 * sigma * sigma))
    return (1.0 - g / g.sum()).reshape(-1)


def _tensor(a, device, dtype) -> torch.Tensor:
    if isinstance(a, torch.Tensor):
        return a.to(device=device, dtype=dtype)
    return torch.as_tensor(np.asarray(a), dtype=dtype, device=device)


def knn_refine(range_image, label_image, pixel_map, point_range, n_classes: int, k: int = 5,
               window: int = 5, sigma: float = 1.0, cutoff: float = 1.0, *, device=None,
               chunk: int = CHUNK):
    """Per-point labels after the KNN vote (module docstring).

    ``range_image``: (H, W) the winners' range; ``label_image``: (H, W) predicted class per
    pixel (< 0: none); ``pixel_map``: the frame's ``PixelMap`` (each point's pixel; its empty
    pixels are not candidates); ``point_range``: (n,) each point's range. numpy in, numpy
    int64 out; a tensor range image gives a tensor on its device (``device`` overrides).
    ``cutoff`` <= 0 or None: no cutoff.
    """
    if window < 1 or window % 2 == 0:
        raise ValueError(f"window must be a positive odd number, got {window}")
    if k < 1:
        raise ValueError(f"k must be at least 1, got {k}")
    as_tensor = isinstance(range_image, torch.Tensor)
    if device is None:
        device = range_image.device if as_tensor else torch.device("cpu")
    H, W = pixel_map.height, pixel_map.width
    rng = _tensor(range_image, device, torch.float32)
    lab = _tensor(label_image, device, torch.int64)
    if rng.shape != (H, W) or lab.shape != (H, W):
        raise ValueError(f"range image {tuple(rng.shape)} and label image {tuple(lab.shape)} for a {H} x {W} map")
    if lab.numel() and int(lab.max()) >= n_classes:
        raise ValueError(f"label image holds class {int(lab.max())}, but n_classes is {n_classes}")
    filled = _tensor(pixel_map.mask(), device, torch.bool) & (lab >= 0)
    # candidates: filled, labelled pixels; anything else (and the border) infinitely far.
    # Unfolded to (pixels, window^2): a point's window is one row (gathering rows is fast).
    pad = window // 2
    cand = torch.where(filled, rng, torch.full_like(rng, float("inf")))
    ranges = F.unfold(F.pad(cand[None, None], (pad, pad, pad, pad), value=float("inf")), window)[0].T.contiguous()
    labels = F.unfold(F.pad(torch.where(filled, lab, 0).to(torch.float32)[None, None], (pad, pad, pad, pad)),
                      window)[0].T.to(torch.int32).contiguous()
    weight = inverse_gaussian(window, sigma).to(device=device, dtype=torch.float32)[None, :]
    centre = (window * window) // 2
    k = min(k, window * window)
    limit = float("inf") if cutoff is None or cutoff <= 0 else float(cutoff)

    pixel = _tensor(pixel_map.pixel(), device, torch.int64)
    r_point = _tensor(point_range, device, torch.float32)
    flat_filled = filled.reshape(-1)
    out = torch.full((pixel.numel(),), -1, dtype=torch.int64, device=device)
    todo = torch.nonzero(pixel >= 0).flatten()
    for start in range(0, todo.numel(), chunk):
        idx = todo[start:start + chunk]
        p = pixel[idx]
        dist = (ranges[p] - r_point[idx, None]).abs()
        dist[:, centre] = torch.where(flat_filled[p], 0.0, float("inf"))    # the point itself
        near, pick = (dist * weight).topk(k, dim=1, largest=False)
        votes = torch.gather(labels[p], 1, pick).to(torch.int64)
        votes = torch.where(near <= limit, votes, n_classes)                # n_classes: no vote
        counts = torch.zeros((idx.numel(), n_classes + 1), dtype=torch.int64, device=device)
        counts.scatter_add_(1, votes, torch.ones_like(votes))
        counts = counts[:, :n_classes]
        out[idx] = torch.where(counts.sum(dim=1) > 0, counts.argmax(dim=1), -1)
    return out if as_tensor else out.cpu().numpy()
