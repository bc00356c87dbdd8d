import os
import pathlib
from typing import Dict, List, Optional, Tuple, Union

def run_experiment(
    config: Union[str, "os.PathLike[str]"],
    out_dir: Union[str, "os.PathLike[str]"] = "results",
    quick: bool = False,
    seeds: Optional[int] = None,
    samples: Optional[int] = None,
    jobs: Optional[int] = None,
    root: Optional[Union[str, "os.PathLike[str]"]] = None,
) -> Tuple[pathlib.Path, List[Dict[str, Union[str, int, float]]]]:
    """Run an experiment file (a built-in name or a path) as ``cargo xtask experiment`` does.

    Returns the experiment directory and the rows of its ``summary.csv``.
    """

__all__ = ["run_experiment"]
