"""setup.sh compiles the partition's numba kernels through ``compile_kernels``; it must run and
leave every kernel the partition uses compiled."""

from __future__ import annotations

from pcss.points import cutpursuit, maxflow
from pcss.points.partition import compile_kernels


def test_compile_kernels_runs_and_compiles_the_partitions_kernels():
    compile_kernels()
    for kernel in (maxflow.solve_groups, maxflow.csr_within, cutpursuit._two_means, cutpursuit._terminal,
                   cutpursuit._union_find, cutpursuit._isolated, cutpursuit._settled, cutpursuit._tries, cutpursuit._units,
                   cutpursuit._sums, cutpursuit._energy_terms, cutpursuit._disjoint):
        assert kernel.signatures, kernel.__name__
