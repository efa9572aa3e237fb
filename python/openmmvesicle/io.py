"""Reading and writing membranes: a .npz archive for restarts, ASCII PLY and legacy VTK for viewers (ParaView).

Positions are (N, 3) float arrays in nm, triangles (M, 3) int arrays of vertex indices (counterclockwise seen
from outside).
"""
import json
import os
import tempfile

import numpy as np

from .mesh import positions_nm

__all__ = ["save_vesicle", "load_vesicle", "write_ply", "write_vtk", "write_atomic", "save_checkpoint",
           "load_checkpoint", "CheckpointReporter", "deserialize"]

_FORMAT = "openmmvesicle-vesicle-1"


def write_atomic(path, data):
    """Write ``data`` (bytes) to ``path`` so that the file is either the old one or the new one, never a part.

    The bytes go to a temporary file in the same folder, are flushed to the disk (fsync), and the temporary file
    replaces ``path`` with ``os.replace`` (atomic on POSIX): a process killed at any moment leaves the previous
    complete file behind (and at worst a stray temporary file).
    """
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(dir=folder, prefix="." + os.path.basename(path) + ".", suffix=".tmp")
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # the mode open() would give (mkstemp makes it private)
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def deserialize(text):
    """``openmm.XmlSerializer.deserialize(text)`` after checking that ``text`` is well-formed XML.

    OpenMM 7.7's XML reader (irrXML, inside libOpenMM) reads past the end of a document that stops inside a tag
    (a file cut short): AddressSanitizer reports it as a segmentation fault, and without it the result depends on
    what lies behind the buffer. Python's expat parser checks the text first, so a damaged file raises
    ``ValueError`` naming the line and column instead. Accepts ``str`` or ``bytes``; returns what OpenMM returns
    (a System, an Integrator, a State or a Force; cast a MembraneForce with ``MembraneForce.cast``).
    """
    import xml.parsers.expat
    import openmm
    if isinstance(text, bytes):
        text = text.decode("utf-8")
    parser = xml.parsers.expat.ParserCreate()
    try:
        parser.Parse(text, True)
    except xml.parsers.expat.ExpatError as e:
        raise ValueError("deserialize: the XML is damaged or cut short (%s)" % e) from None
    return openmm.XmlSerializer.deserialize(text)


def _context(simulation_or_context, name):
    import openmm
    context = getattr(simulation_or_context, "context", simulation_or_context)
    if not isinstance(context, openmm.Context):
        raise TypeError("%s: expected an openmm.Context or an openmm.app.Simulation, got %r"
                        % (name, type(simulation_or_context).__name__))
    return context


def save_checkpoint(simulation_or_context, path):
    """Save a checkpoint of a Context (or of an ``openmm.app.Simulation``'s Context) to ``path``, atomically.

    Unlike ``Context.createCheckpoint`` / ``Simulation.saveCheckpoint``, it holds the triangles of every
    MembraneForce (which bond flips change) under every integrator (Verlet, Langevin, MPCDIntegrator), with the
    flips' random state: :func:`load_checkpoint` continues the run bit for bit, in this process or another. The
    file is OpenMM's checkpoint and each MembraneForce's state in one frame with a format version and a checksum
    (``openmmvesicle.createContextCheckpoint``); it is written by :func:`write_atomic`, so a run killed while
    saving keeps its previous checkpoint. Returns the number of bytes written.
    """
    from .vesicleplugin import createContextCheckpoint
    data = createContextCheckpoint(_context(simulation_or_context, "save_checkpoint"))
    write_atomic(path, data)
    return len(data)


_CONTEXT_CHECKPOINT_MAGIC = b"OVContxt"  # the first bytes of createContextCheckpoint's frame


def load_checkpoint(simulation_or_context, path, legacy=False):
    """Restore a checkpoint of :func:`save_checkpoint` from ``path`` into a Context (or a Simulation's Context) of
    the same System on the same platform: positions, velocities, parameters, the integrator's state (under
    MPCDIntegrator the solvent) and every MembraneForce's triangles and flip state. A damaged or cut file raises
    ``openmm.OpenMMException`` ("corrupted"/"truncated") before anything is loaded.

    With ``legacy=True`` a file that is not one of :func:`save_checkpoint` (no frame at its start) is loaded as
    OpenMM's own ``Context.createCheckpoint`` bytes (files of ``Simulation.saveCheckpoint``, of older versions of
    :meth:`openmmvesicle.runs.Run.advance`).
    """
    from .vesicleplugin import loadContextCheckpoint
    context = _context(simulation_or_context, "load_checkpoint")
    with open(path, "rb") as f:
        data = f.read()
    if legacy and not data.startswith(_CONTEXT_CHECKPOINT_MAGIC):
        context.loadCheckpoint(data)
        return
    loadContextCheckpoint(context, data)


class CheckpointReporter:
    """An ``openmm.app`` reporter that saves :func:`save_checkpoint` files every ``reportInterval`` steps.

    Unlike ``openmm.app.CheckpointReporter`` (which writes ``Context.createCheckpoint`` into an open file), each
    checkpoint holds the triangulation under every integrator and is written atomically (temporary file and
    ``os.replace``): a run killed at any moment leaves a complete checkpoint of its last report behind. Restore it
    with :func:`load_checkpoint`.
    """

    def __init__(self, file, reportInterval):
        self._path = os.fspath(file)
        self._reportInterval = int(reportInterval)
        if self._reportInterval < 1:
            raise ValueError("CheckpointReporter: reportInterval must be at least 1, got %r" % reportInterval)

    def describeNextReport(self, simulation):
        """Steps to the next report; no positions, velocities, forces or energies needed (OpenMM's reporter API)."""
        steps = self._reportInterval - simulation.currentStep % self._reportInterval
        return (steps, False, False, False, False)

    def report(self, simulation, state):
        """Save the checkpoint (OpenMM's reporter API)."""
        save_checkpoint(simulation, self._path)


def _as_mesh(positions, triangles, name):
    x = positions_nm(positions, name)
    t = np.asarray(triangles)
    if t.ndim != 2 or t.shape[1] != 3:
        raise ValueError("%s: triangles must be an (M, 3) array, got shape %s" % (name, t.shape))
    if len(t) and not np.issubdtype(t.dtype, np.integer):
        if not np.all(np.mod(t, 1) == 0):
            raise ValueError("%s: triangles must hold integer vertex indices" % name)
    t = t.astype(np.int64)
    if len(t) and (t.min() < 0 or t.max() >= len(x)):
        raise ValueError("%s: triangle indices must lie in [0, %d), got [%d, %d]" % (name, len(x), t.min(), t.max()))
    return x, t


def _jsonable(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError("not JSON serializable: %r" % type(value))


def save_vesicle(path, positions, triangles, **metadata):
    """Save a membrane to a .npz file at ``path`` (the name is used as given; no extension is appended).

    Stored: positions (N, 3) float64 (nm), triangles (M, 3) int64, and the keyword arguments as JSON
    (numbers, strings, booleans, None, lists and dicts; numpy scalars and arrays become numbers and lists),
    for instance ``kappa=20.0, kT=1.0, step=1000, time=0.1`` (give units in the names or docs: nm, ps, amu,
    kJ/mol). No pickle is used, so loading a file cannot run code.
    """
    x, t = _as_mesh(positions, triangles, "save_vesicle")
    try:
        text = json.dumps(metadata, default=_jsonable, allow_nan=True)
    except (TypeError, ValueError) as error:
        raise ValueError("save_vesicle: metadata must be JSON-serializable: %s" % error)
    with open(path, "wb") as f:
        np.savez_compressed(f, format=np.array(_FORMAT), positions=x, triangles=t, metadata=np.array(text))


def load_vesicle(path):
    """Load a file written by :func:`save_vesicle`: returns (positions (N, 3) float nm, triangles (M, 3) int,
    metadata dict)."""
    with np.load(path, allow_pickle=False) as data:
        if "format" not in data.files or str(data["format"]) != _FORMAT:
            raise ValueError("load_vesicle: %s is not a vesicle file written by openmmvesicle.io.save_vesicle" % path)
        x, t = data["positions"], data["triangles"]
        metadata = json.loads(str(data["metadata"]))
    x, t = _as_mesh(x, t, "load_vesicle")
    return x, t, metadata


def write_ply(path, positions, triangles, comment="openmmvesicle membrane, nm"):
    """Write the membrane as an ASCII PLY file (vertices as double x, y, z in nm; faces as vertex index lists),
    which ParaView, MeshLab and Blender read."""
    x, t = _as_mesh(positions, triangles, "write_ply")
    if "\n" in comment:
        raise ValueError("write_ply: the comment must be one line")
    with open(path, "w") as f:
        f.write("ply\nformat ascii 1.0\ncomment %s\n" % comment)
        f.write("element vertex %d\nproperty double x\nproperty double y\nproperty double z\n" % len(x))
        f.write("element face %d\nproperty list uchar int vertex_indices\nend_header\n" % len(t))
        for p in x:
            f.write("%.17g %.17g %.17g\n" % tuple(p))
        for a, b, c in t:
            f.write("3 %d %d %d\n" % (a, b, c))


def write_vtk(path, positions, triangles, point_data=None, title="openmmvesicle membrane (nm)"):
    """Write the membrane as a legacy ASCII VTK POLYDATA file (ParaView, VisIt).

    ``point_data``: an optional dict name -> array with one value per vertex: (N,) arrays are written as
    SCALARS, (N, 3) arrays as VECTORS (for example velocities in nm/ps or forces in kJ/mol/nm). Names must
    not contain white space.
    """
    x, t = _as_mesh(positions, triangles, "write_vtk")
    if "\n" in title or len(title) > 255:
        raise ValueError("write_vtk: the title must be one line of at most 255 characters")
    fields = []
    for key, value in (point_data or {}).items():
        if not isinstance(key, str) or not key or any(ch.isspace() for ch in key):
            raise ValueError("write_vtk: point_data names must be non-empty strings without spaces, got %r" % (key,))
        a = np.asarray(value, dtype=float)
        if a.shape == (len(x),):
            fields.append(("SCALARS %s double 1\nLOOKUP_TABLE default\n" % key, a[:, None]))
        elif a.shape == (len(x), 3):
            fields.append(("VECTORS %s double\n" % key, a))
        else:
            raise ValueError("write_vtk: point_data %r must have shape (%d,) or (%d, 3), got %s"
                             % (key, len(x), len(x), a.shape))
    with open(path, "w") as f:
        f.write("# vtk DataFile Version 3.0\n%s\nASCII\nDATASET POLYDATA\n" % title)
        f.write("POINTS %d double\n" % len(x))
        for p in x:
            f.write("%.17g %.17g %.17g\n" % tuple(p))
        f.write("POLYGONS %d %d\n" % (len(t), 4 * len(t)))
        for a, b, c in t:
            f.write("3 %d %d %d\n" % (a, b, c))
        if fields:
            f.write("POINT_DATA %d\n" % len(x))
            for header, a in fields:
                f.write(header)
                for row in a:
                    f.write(" ".join("%.17g" % v for v in row) + "\n")
