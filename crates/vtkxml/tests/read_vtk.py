"""Reads files written by the vtkxml crate with VTK's own XML readers (the
ones ParaView uses) and prints what VTK sees, one fact per line:

    <file name> <key> <value> <value> ...

The Rust test `vtk_reader.rs` runs this script and compares the facts with
what it wrote. Anything VTK reports while reading (errors or warnings) makes
the script exit non-zero.

Usage: python3 read_vtk.py FILE...   (.vtp, .vtr or .pvd)
"""

import os
import sys
import xml.etree.ElementTree as ET

import vtk
from vtk.util.numpy_support import vtk_to_numpy

# Capture VTK's messages instead of letting them go to stderr unnoticed:
# a reader that merely warns still returns (partial) data.
MESSAGES = vtk.vtkStringOutputWindow()
vtk.vtkOutputWindow.SetInstance(MESSAGES)

READERS = {
    ".vtp": vtk.vtkXMLPolyDataReader,
    ".vtr": vtk.vtkXMLRectilinearGridReader,
}


def fail(msg):
    print(f"read_vtk.py: {msg}", file=sys.stderr)
    sys.exit(1)


def emit(file, key, values):
    print(os.path.basename(file), key, *[str(v) if isinstance(v, str) else repr(v) for v in values])


def read(path):
    reader = READERS[os.path.splitext(path)[1]]()
    if not reader.CanReadFile(path):
        fail(f"{type(reader).__name__} cannot read {path}")
    reader.SetFileName(path)
    reader.Update()
    if reader.GetErrorCode() != 0 or MESSAGES.GetOutput():
        fail(f"VTK complained reading {path}: code {reader.GetErrorCode()}: {MESSAGES.GetOutput()}")
    return reader.GetOutput()


def emit_arrays(file, attributes):
    for i in range(attributes.GetNumberOfArrays()):
        a = attributes.GetArray(i)
        values = vtk_to_numpy(a)
        emit(file, "array:" + a.GetName(),
             [a.GetNumberOfComponents(), str(values.dtype)] + values.ravel().tolist())


def flat(vtk_array):
    return vtk_to_numpy(vtk_array).ravel().tolist()


def polydata(path):
    poly = read(path)
    n = poly.GetNumberOfPoints()
    emit(path, "npoints", [n])
    emit(path, "nverts", [poly.GetNumberOfVerts()])
    emit(path, "ncells", [poly.GetNumberOfCells()])
    ids = vtk.vtkIdList()
    for i in range(poly.GetNumberOfCells()):
        if poly.GetCellType(i) != vtk.VTK_VERTEX:
            fail(f"{path}: cell {i} is not a vertex")
        poly.GetCellPoints(i, ids)
        if ids.GetNumberOfIds() != 1 or ids.GetId(0) != i:
            fail(f"{path}: vertex cell {i} does not hold exactly point {i}")
    emit(path, "points", flat(poly.GetPoints().GetData()) if n else [])
    emit_arrays(path, poly.GetPointData())


def rectilinear(path):
    grid = read(path)
    emit(path, "dims", list(grid.GetDimensions()))
    emit(path, "ncells", [grid.GetNumberOfCells()])
    emit(path, "coords_x", flat(grid.GetXCoordinates()))
    emit(path, "coords_y", flat(grid.GetYCoordinates()))
    emit(path, "coords_z", flat(grid.GetZCoordinates()))
    centers = []
    for c in range(grid.GetNumberOfCells()):
        b = grid.GetCell(c).GetBounds()
        centers += [(b[0] + b[1]) / 2, (b[2] + b[3]) / 2, (b[4] + b[5]) / 2]
    emit(path, "cell_centers", centers)
    emit_arrays(path, grid.GetCellData())


def collection(path):
    # ElementTree is a strict XML parser, so this also checks well-formedness.
    root = ET.parse(path).getroot()
    if root.tag != "VTKFile" or root.get("type") != "Collection":
        fail(f"{path}: not a VTK Collection")
    datasets = root.find("Collection").findall("DataSet")
    emit(path, "times", [float(d.get("timestep")) for d in datasets])
    emit(path, "files", [d.get("file") for d in datasets])
    npoints = []
    for d in datasets:
        member = os.path.join(os.path.dirname(path), d.get("file"))
        if not os.path.exists(member):
            fail(f"{path} lists missing file {member}")
        npoints.append(read(member).GetNumberOfPoints())
    emit(path, "npoints", npoints)
    # vtkPVDReader ships with ParaView's Python, not with the `vtk` wheel.
    pvd_reader = getattr(vtk, "vtkPVDReader", None)
    if pvd_reader is None:
        emit(path, "reader", ["ElementTree"])
    else:
        r = pvd_reader()
        r.SetFileName(path)
        r.UpdateInformation()
        emit(path, "reader", ["vtkPVDReader"])
        emit(path, "reader_timesteps", [r.GetNumberOfTimeSteps()])


def main():
    if len(sys.argv) < 2:
        fail(__doc__)
    emit("vtk", "version", [vtk.vtkVersion.GetVTKVersion()])
    handlers = {".vtp": polydata, ".vtr": rectilinear, ".pvd": collection}
    for path in sys.argv[1:]:
        ext = os.path.splitext(path)[1]
        if ext not in handlers:
            fail(f"unsupported file {path}")
        handlers[ext](path)


main()
