"""Run by ParaView's own Python (pvpython), not by pytest: opens each file as File > Open does
(OpenDataFile picks ParaView's reader: the PVD reader for a .pvd series, the XML PolyData reader for
a .vtp) and writes what ParaView read as JSON.

    pvpython paraview_read.py OUT.json FILE [FILE...]

For each file: its reader, its time steps, and at each step (the reader updated to that time,
the data fetched from the server) the points, the triangles and every point array."""

import json
import sys

from paraview import servermanager
from paraview.simple import OpenDataFile
from vtkmodules.util.numpy_support import vtk_to_numpy


def _read(path: str) -> dict:
    reader = OpenDataFile(path)
    times = list(reader.TimestepValues) if hasattr(reader, "TimestepValues") else []
    times = times if isinstance(times, list) else [times]
    steps = []
    for time in times or [None]:
        reader.UpdatePipeline() if time is None else reader.UpdatePipeline(time)
        data = servermanager.Fetch(reader)
        points = data.GetPoints()
        arrays = data.GetPointData()
        polys = data.GetPolys()
        steps.append({
            "time": time,
            "points": [] if points is None else vtk_to_numpy(points.GetData()).tolist(),
            "triangles": vtk_to_numpy(polys.GetConnectivityArray()).reshape(-1, 3).tolist()
            if polys.GetNumberOfCells() else [],
            "arrays": {arrays.GetArrayName(k): vtk_to_numpy(arrays.GetArray(k)).tolist()
                       for k in range(arrays.GetNumberOfArrays())},
        })
    return {"reader": reader.GetXMLName(), "times": times, "steps": steps}


if __name__ == "__main__":
    out, files = sys.argv[1], sys.argv[2:]
    with open(out, "w") as file:
        json.dump({path: _read(path) for path in files}, file)
