"""Write the config files generated from declared settings (``tail_ilc_core.declared``):
each package's defaults, one line of meaning and range per setting. ``make config``;
``--check`` exits 1 when a file on disk differs from its declarations."""
from __future__ import annotations

import argparse
import importlib
import sys
from pathlib import Path

from tail_ilc_core.declared import yaml_reference

ROOT = Path(__file__).resolve().parents[1]
# (file, module, class, ROS params file section or None for a plain mapping)
GENERATED = [
    ("src/mmpa_model/config/mmpa.yaml", "mmpa_model.parameters", "MMPAParameters", "/**"),
    ("src/mmpa_sim/config/sim.yaml", "mmpa_model.sim_node_settings", "SimNodeSettings",
     "/**"),
    ("src/ilc_expert/config/expert.yaml", "ilc_expert.settings", "ExpertSettings", "/**"),
    ("src/tail_ilc_ff/config/train.yaml", "tail_ilc_ff.training.training_config", "TrainingConfig",
     None),
    ("src/tail_ilc_ff/config/server.yaml", "tail_ilc_ff.serving.server_settings", "ServerSettings",
     "/**"),
    ("src/trajectory_server/config/server.yaml", "trajectory_server.server_settings",
     "ServerSettings", "/**"),
]


def generated() -> dict[Path, str]:
    """Path -> the text its declarations give."""
    out = {}
    for path, module_name, cls_name, section in GENERATED:
        module = importlib.import_module(module_name)
        out[ROOT / path] = yaml_reference(getattr(module, cls_name), module.HEADER, section)
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--check", action="store_true", help="compare, do not write")
    args = p.parse_args(argv)
    stale = []
    for path, text in generated().items():
        if args.check:
            if not path.exists() or path.read_text() != text:
                stale.append(path)
        else:
            path.write_text(text)
            print(f"wrote {path.relative_to(ROOT)}")
    for path in stale:
        print(f"{path.relative_to(ROOT)}: differs from its declarations (run make config)")
    return 1 if stale else 0


if __name__ == "__main__":
    sys.exit(main())
