"""Chapter 2's eight classifiers, built from config: StandardScaler + estimator in a Pipeline.

The thesis (section 2.4.11) uses scikit-learn with "optimized parameters ... unchanged during
the study" but does not print them, so the defaults here are scikit-learn's own except where a
choice is needed to match the text or to be reproducible:

- ``svm`` is a linear SVM trained by stochastic gradient descent (``SGDClassifier``, hinge
  loss; section 2.4.8). The thesis's OA tables head its column "SGD", Table 2.9 "SVM".
- ``knn`` weights neighbours by inverse distance (section 2.4.9: "weighted in inverse
  proportion to their distance").
- ``lr`` and ``mlp`` get more iterations than scikit-learn's default so that they converge
  on hundreds of thousands of standardised points instead of stopping with a warning.
- every estimator that draws random numbers gets ``random_state`` from the run's seed.

Threads: ``n_jobs`` is set from ``threads`` for the estimators that parallelise through joblib
(RF, KNN, SGD's one-vs-all); BLAS-bound ones (LDA, LR, MLP) are limited with threadpoolctl
during fit and predict. ``n_jobs`` is therefore not a config parameter.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from pcss.errors import ConfigError

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ClassifierSpec:
    """One registry entry: the estimator's import path, defaults, and the thesis's labels."""

    name: str
    estimator: str                     # "module:Class"
    label: str                         # column head in Tables 2.3-2.6
    defaults: Mapping[str, Any] = field(default_factory=dict)
    parallel: bool = False             # takes n_jobs
    aliases: tuple[str, ...] = ()

    def cls(self):
        import importlib

        module, _, name = self.estimator.partition(":")
        return getattr(importlib.import_module(module), name)


CLASSIFIERS: dict[str, ClassifierSpec] = {s.name: s for s in (
    ClassifierSpec("lda", "sklearn.discriminant_analysis:LinearDiscriminantAnalysis", "LDA",
                   {}, aliases=("linear_discriminant_analysis",)),
    ClassifierSpec("rf", "sklearn.ensemble:RandomForestClassifier", "RF",
                   {"n_estimators": 100}, parallel=True, aliases=("random_forest",)),
    ClassifierSpec("gnb", "sklearn.naive_bayes:GaussianNB", "GNB", {},
                   aliases=("gaussian_nb", "naive_bayes")),
    ClassifierSpec("lr", "sklearn.linear_model:LogisticRegression", "LR",
                   {"max_iter": 1000}, aliases=("logistic_regression",)),
    ClassifierSpec("mlp", "sklearn.neural_network:MLPClassifier", "MLP",
                   {"hidden_layer_sizes": (100,), "max_iter": 300}, aliases=("multilayer_perceptron",)),
    ClassifierSpec("dt", "sklearn.tree:DecisionTreeClassifier", "DT", {},
                   aliases=("decision_tree",)),
    ClassifierSpec("svm", "sklearn.linear_model:SGDClassifier", "SGD",
                   {"loss": "hinge"}, parallel=True, aliases=("sgd", "linear_svm")),
    ClassifierSpec("knn", "sklearn.neighbors:KNeighborsClassifier", "KNN",
                   {"n_neighbors": 5, "weights": "distance"}, parallel=True,
                   aliases=("k_nearest_neighbours", "k_nearest_neighbors")),
)}

ORDER = tuple(CLASSIFIERS)   # the thesis's column order: LDA RF GNB LR MLP DT SGD KNN
_ALIASES = {a: s.name for s in CLASSIFIERS.values() for a in (s.name, *s.aliases)}


def canonical_name(name: str) -> str:
    """Registry key of a classifier name or alias (case-insensitive); ConfigError if unknown."""
    key = str(name).strip().lower()
    if key not in _ALIASES:
        raise ConfigError(f"unknown classifier {name!r}; known: {list(ORDER)} "
                          f"(aliases {sorted(set(_ALIASES) - set(ORDER))})")
    return _ALIASES[key]


def _estimator(spec: ClassifierSpec, params: Mapping[str, Any], threads: int | None,
               seed: int | None):
    cls = spec.cls()
    known = set(cls().get_params())
    where = f"classifier {spec.name!r}"
    unknown = sorted(set(params) - known)
    if unknown:
        raise ConfigError(f"{where}: unknown parameter(s) {unknown}; known: {sorted(known)}")
    if "n_jobs" in params:
        raise ConfigError(f"{where}: parameter 'n_jobs' is set from the job's threads, not config")
    kwargs = {**spec.defaults, **params}
    if "random_state" in known and seed is not None:
        kwargs.setdefault("random_state", int(seed))
    if spec.parallel:
        kwargs["n_jobs"] = int(threads) if threads else 1
    est = cls(**kwargs)
    _validate_values(est, where)
    return est


def _validate_values(est, where: str) -> None:
    """Check parameter values now (scikit-learn otherwise checks them only inside fit)."""
    validate = getattr(est, "_validate_params", None)
    if validate is None:   # a scikit-learn without this private hook: fit will check
        return
    try:
        validate()
    except (ValueError, TypeError) as exc:   # its InvalidParameterError is both
        raise ConfigError(f"{where}: {exc}") from exc


def build_classifier(name: str, params: Mapping[str, Any] | None = None,
                     threads: int | None = 1, seed: int | None = 0):
    """A ``Pipeline([("scale", StandardScaler()), ("clf", estimator)])`` from config.

    ``params`` override the registry defaults; an unknown name, parameter or value is a
    ConfigError naming it.
    """
    from sklearn.pipeline import Pipeline
    from sklearn.preprocessing import StandardScaler

    spec = CLASSIFIERS[canonical_name(name)]
    if params is not None and not isinstance(params, Mapping):
        raise ConfigError(f"classifier {spec.name!r}: parameters must be a mapping, got {params!r}")
    est = _estimator(spec, dict(params or {}), threads, seed)
    return Pipeline([("scale", StandardScaler()), ("clf", est)])


def _blas_limit(threads: int | None):
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=int(threads) if threads else None)


def fit_model(model, X, y, threads: int | None = None) -> float:
    """Fit ``model`` in place on (X, y); return the training time in seconds (wall clock)."""
    X = np.asarray(X, np.float32)
    y = np.asarray(y)
    if X.shape[0] != y.shape[0] or X.shape[0] == 0:
        raise ValueError(f"cannot fit on X {X.shape} and y {y.shape}")
    with _blas_limit(threads):
        start = time.perf_counter()
        model.fit(X, y)
        seconds = time.perf_counter() - start
    log.info("trained %s on %d points x %d features in %.2f s",
             type(model[-1]).__name__, X.shape[0], X.shape[1], seconds)
    return seconds


def predict(model, X, threads: int | None = None,
            batch_size: int = 1 << 18) -> tuple[np.ndarray, float]:
    """Predicted class ids for X and the test time in seconds; predicts in batches so that
    KNN's distance matrices and the RF's votes stay small on millions of points."""
    X = np.asarray(X, np.float32)
    out = np.empty(X.shape[0], dtype=np.int64)
    with _blas_limit(threads):
        start = time.perf_counter()
        for a in range(0, X.shape[0], batch_size):
            out[a:a + batch_size] = model.predict(X[a:a + batch_size])
        seconds = time.perf_counter() - start
    log.info("predicted %d points in %.2f s", X.shape[0], seconds)
    return out, seconds
