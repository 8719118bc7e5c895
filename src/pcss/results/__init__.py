"""Result documents: the one contract between the stages that produce results and the report.

Every method family (Chapter 2's classifiers, the range-image networks, the point networks)
writes the same documents, so one report reads them all:

- ``metrics``: a confusion matrix and the scores derived from it, with the run's keys;
- ``importance``: per-feature importances of one model;
- ``ranking``: feature scores per scorer, and the selections made from them;
- ``predictions``: per-point predicted classes of a split's core points.

Each document has ``format`` and ``format_version``; each names its run with the neutral keys
of ``pcss.results.run`` (stage, method, variant, dataset, split and their labels).
"""
