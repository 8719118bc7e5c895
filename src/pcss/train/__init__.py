"""Training and using the torch models of pcss: one loop, one checkpoint format, one model file format.

- ``fit`` trains any model on dict items ``{"inputs": ..., "target": ...}`` (``loop``), with
  ``TrainConfig`` (``config``), on the device ``pick_device`` chooses (``device``), and resumes
  from its ``last.pt`` (``checkpoint``); ``History`` is what it did.
- ``class_weights`` and ``WeightedCrossEntropy``: the weighted loss of thesis eq. 3.14 (``losses``).
- ``save_weights`` / ``load_weights``: safetensors plus a JSON sidecar, executing nothing when
  loaded (``model_files``).
- ``holdout`` splits training data for validation; ``predict_logits`` runs a trained model.
"""

from pcss.lazy import lazy_names

# Each name's module, imported on first use (PEP 562): the workflow's plans read TrainConfig
# while the Snakefile loads, in every cluster job again, and need no torch for it.
_HOMES = {
    "TrainConfig": "config", "pick_device": "device",
    "LOSSES": "losses", "FocalLoss": "losses", "LovaszSoftmax": "losses",
    "WeightedCrossEntropy": "losses", "build_loss": "losses", "class_weights": "losses",
    "History": "loop", "derive_seed": "loop", "fit": "loop", "holdout": "loop", "predict_logits": "loop",
    "ModelFileError": "model_files", "load_weights": "model_files", "save_weights": "model_files",
}
__getattr__, __dir__ = lazy_names(__name__, globals(), _HOMES)


__all__ = [
    "TrainConfig", "fit", "History", "pick_device", "class_weights", "WeightedCrossEntropy",
    "save_weights", "load_weights", "holdout", "predict_logits", "derive_seed", "ModelFileError",
    "FocalLoss", "LovaszSoftmax", "build_loss", "LOSSES",
]
