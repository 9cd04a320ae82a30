"""The command-line clients of the server: `request` (request_cli.py) and `adapt`
(adapt_cli.py).

May import: tail_ilc_ff.students, tail_ilc_ff.models, tail_ilc_ff.serving.
Nothing more (tests/test_packages.py)."""
