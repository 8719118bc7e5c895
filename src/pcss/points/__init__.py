"""Chapter 4's point networks: RandLA-Net on the feature subsets, and Superpoint Graph (its
partition, graph and network so far; training and the workflow to come).

- ``randlanet``: the network in pure torch (channel-last tensors; the architecture and parameter
  count of Open3D-ML's RandLANet, which the parity benchmark checks it against).
- ``sampling``: everything index-based, prepared in the data loader on numpy arrays: grid
  sub-sampling, per-layer neighbour / sub-sampling / up-sampling indices, the spatially regular
  sampler and test-time voting.
- ``partition``, ``cutpursuit``, ``maxflow``: Superpoint Graph's partition into superpoints
  (voxel grid, geometric features, kNN graph, ℓ0 cut pursuit with pcss's own minimum cut);
  ``superedges``: its graph of superpoints and the 13 edge features; numpy, scipy and numba,
  no torch. ``spg``: its network (PointNet embedding, ECC-GRU, classifier) in pure torch;
  ``spg_data``: the graph file of a split (npz, no pickles) and the network's inputs.
"""
