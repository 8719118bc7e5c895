"""The MDL discretiser on intervals of many classes: Fayyad & Irani's cost holds 3^k, a float
overflow from k = 647 classes on, which the cost no longer forms. (``pcss rank`` refuses a
label of more than 256 classes before any scorer: tests/cli/test_hardening.py.)"""

from __future__ import annotations

import numpy as np

from pcss.selection.discretise import discretise, mdl_codes


def test_mdl_discretises_a_feature_over_a_thousand_classes():
    rng = np.random.default_rng(0)
    y = np.repeat(np.arange(1000), 3)
    x = y + rng.random(y.size) * 0.1            # each class its own narrow band of x
    codes, cuts = mdl_codes(x, y, 1000)
    assert codes.shape == x.shape and len(cuts) >= 1 and np.all(np.diff(codes[np.argsort(x)]) >= 0)
    assert np.array_equal(discretise(x, y, 1000), codes)

