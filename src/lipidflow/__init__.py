"""lipidflow: fluid deformable surfaces carrying a lipid order parameter (Nitschke, Sischka, Voigt)."""
from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("lipidflow")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
