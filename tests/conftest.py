"""The tests keep flatnr's cache under the ignored _build/ folder, never in the user's home."""

import os
from pathlib import Path

os.environ.setdefault("FLATNR_CACHE", str(Path(__file__).resolve().parents[1] / "_build" /
                                          "flatnr-cache"))
