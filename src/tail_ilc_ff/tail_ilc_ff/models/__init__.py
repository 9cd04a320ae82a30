"""A trained model: of one axis (model.py: its students, policies and novelty;
model_config.py: what it is) and of every axis (model_set.py: saved and loaded whole),
and the novelty score of a task (novelty.py).

May import: tail_ilc_ff.students.
Nothing more (tests/test_packages.py)."""
