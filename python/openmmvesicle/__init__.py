"""openmm-vesicle: Noguchi–Gompper vesicles and red blood cells in MPCD flow, as an OpenMM plugin.

Importing this package imports ``openmm`` (which loads OpenMM's own plugins) and then loads this
package's kernel plugins, so that ``openmm.Context`` finds the Reference and CPU kernels of
:class:`MembraneForce`. Units are OpenMM's: nm, ps, amu, kJ/mol.
"""
import os as _os

import openmm as _openmm

from . import _openmm_build

_PLUGIN_DIR = _os.path.normpath(_os.path.join(_os.path.dirname(__file__), "..", "..", "..", "plugins"))


def _check_openmm(imported_version):
    """The plugins link the libOpenMM they were built against: under another version's openmm module they would
    register their kernels with a second copy of OpenMM, and fail far from the cause."""
    built = _openmm_build.VERSION
    if built and imported_version != built:
        hint = " (it is in %s: put that on PYTHONPATH)" % _openmm_build.PYTHONPATH if _openmm_build.PYTHONPATH else ""
        raise ImportError("openmmvesicle: built against OpenMM %s%s, but imported openmm %s from %s"
                          % (built, hint, imported_version, _os.path.dirname(_openmm.__file__)))


def _load_plugins():
    if not _os.path.isdir(_PLUGIN_DIR):
        raise ImportError("openmmvesicle: plugin folder %s is missing (is the package installed?)" % _PLUGIN_DIR)
    _openmm.Platform.loadPluginsFromDirectory(_PLUGIN_DIR)
    failures = [f for f in _openmm.Platform.getPluginLoadFailures() if _PLUGIN_DIR in f]
    if failures:
        raise ImportError("openmmvesicle: could not load its plugins:\n" + "\n".join(failures))


_check_openmm(_openmm.version.short_version)
_load_plugins()

from .vesicleplugin import MembraneForce, MembraneMeasurements, MPCDIntegrator  # noqa: E402
from .vesicleplugin import createContextCheckpoint, loadContextCheckpoint  # noqa: E402
from . import analysis, builders, flows, io, mesh  # noqa: E402

PLUGIN_DIR = _PLUGIN_DIR
"""The folder holding this package's kernel plugins (for ``OPENMM_PLUGIN_DIR`` or loadPluginsFromDirectory)."""

__all__ = ["MembraneForce", "MembraneMeasurements", "MPCDIntegrator", "createContextCheckpoint",
           "loadContextCheckpoint", "analysis", "builders", "flows", "io", "mesh",
           "PLUGIN_DIR"]
