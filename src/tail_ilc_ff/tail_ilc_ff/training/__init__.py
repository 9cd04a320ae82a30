"""`ros2 run tail_ilc_ff train`: the students trained from an expert dataset (training.py),
its declared settings (training_config.py), the command (train_cli.py) and its figures
(plots.py).

May import: tail_ilc_ff.students, tail_ilc_ff.models.
Nothing more (tests/test_packages.py)."""
