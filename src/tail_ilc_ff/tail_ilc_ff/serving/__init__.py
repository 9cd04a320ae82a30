"""`ros2 run tail_ilc_ff server`: the node (server_node.py) and its declared parameters
(server_settings.py), its admission of requests (request_gate.py), the served models and
their background refit (model_keeper.py, refit.py, refit_guard.py), and the drift
monitor (drift.py).

May import: tail_ilc_ff.students, tail_ilc_ff.models.
Nothing more (tests/test_packages.py)."""
