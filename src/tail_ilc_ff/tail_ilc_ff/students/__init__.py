"""The students: each in one module with its settings, its training and its spec (TAIL-ILC,
LTI-ILC, basis_ff with its columns, NN-ILC, nn_planar, seq_ilc, field_net), the
interface they share (student_api.py), DPCA and the nets' training (dpca.py, mlp.py),
and the one registry (registry.py).

May import: nothing else of tail_ilc_ff.
Nothing more (tests/test_packages.py)."""
