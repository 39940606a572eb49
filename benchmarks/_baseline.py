"""An earlier commit's ``choreo`` package beside the working tree's, for same-process comparisons.

This machine's speed drifts by 10-40 % within an hour, so two versions timed in separate runs
compare the machine as much as the code; importing both into one process and alternating
between them does not.  The package of ``rev`` is extracted with ``git archive`` and imported
as ``choreo_base`` (its imports inside the package are relative, so it runs on its own).
"""

from __future__ import annotations

import importlib
import subprocess
import sys
import tarfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def baseline_module(rev: str, into: Path, module: str):
    """``choreo.<module>`` of commit ``rev`` as ``choreo_base.<module>`` (the package extracted into ``into``)."""
    if "choreo_base" not in sys.modules:
        archive = into / "src.tar"
        with archive.open("wb") as f:
            subprocess.run(["git", "-C", str(REPO), "archive", "--format=tar", rev, "src/choreo"], stdout=f, check=True)
        with tarfile.open(archive) as tar:
            tar.extractall(into, filter="data")
        (into / "src" / "choreo").rename(into / "choreo_base")
        sys.path.insert(0, str(into))
    return importlib.import_module(f"choreo_base.{module}")
