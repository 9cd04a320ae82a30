"""An expert dataset from either of its two forms: a dataset directory (dataset.py) or the
bag of an expert run (bag.py)."""
from __future__ import annotations

from pathlib import Path

from expert_dataset.bag import expert_dataset_from_bag, is_bag
from expert_dataset.dataset import ExpertDataset, read_dataset_directory


def load_expert_dataset(root: str | Path) -> ExpertDataset:
    """The dataset at ``root``: a directory with manifest.json, else a bag; anything else
    is a FileNotFoundError naming the path."""
    root = Path(root)
    if (root / "manifest.json").exists():
        return read_dataset_directory(root)
    if is_bag(root):
        return expert_dataset_from_bag(root)
    raise FileNotFoundError(f"{root}: no manifest.json and no bag: not an expert dataset")
