"""The native part of the package (PyO3): the CLI's commands in-process."""

from typing import Dict, List, Optional, Tuple

import numpy as np

def run(command: str, model: str, source: Optional[str], options: List[str]) -> Tuple[int, str, str]:
    """Run ``servo COMMAND MODEL OPTIONS…`` in-process, the GIL released: (status, message,
    output) with the CLI's exit status, its failure message and what it wrote."""

def columns(text: str) -> Dict[str, np.ndarray]:
    """The columns of a CSV the commands write, as float64 arrays by name."""
