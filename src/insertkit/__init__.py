"""insertkit: peg-in-hole insertion learned from one demonstration and corrected by force.

Reproduces Jha, Romeres, Yerazunis and Nikovski, "Imitation and Supervised
Learning of Compliance for Robotic Assembly" (ECC 2022).

Units are SI everywhere (m, N, N*m, s) unless a name says otherwise.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("insertkit")
except PackageNotFoundError:  # running from a source tree without install
    __version__ = "0.0.0+local"

__all__ = ["__version__"]
