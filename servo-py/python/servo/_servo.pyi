"""The native part of the package (PyO3): the CLI's commands in-process."""

from typing import Dict, List, Optional, Tuple

import numpy as np

def run(
    command: str, model: str, source: Optional[str], options: List[str]
) -> Tuple[int, str, str, Tuple[Optional[float], Optional[float], Optional[float]]]:
    """Run ``servo COMMAND MODEL OPTIONS…`` in-process, the GIL released: (status, message,
    output, checks) with the CLI's exit status, its failure message, what it wrote, and a
    solve's largest constraint residual, Newton residual and tracking error."""

def columns(text: str) -> Dict[str, np.ndarray]:
    """The columns of a CSV the commands write, as float64 arrays by name."""
