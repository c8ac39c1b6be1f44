"""MeshLab's two-step smoothing (Belyaev and Ohtake 2003, `apply_coord_two_steps_smoothing`)
as a peer of `pss denoise`, through pymeshlab, with MeshLab's defaults (3 steps, normal
threshold 60°, 20 normal steps, 20 fit steps):

    python meshlab_two_step.py IN.off OUT.off

Prints the smoothing time in seconds (file I/O excluded). MeshLab refuses a mesh with
unreferenced vertices ("Lack of Compactness"; the scan bun000 has four), so the filter runs
on the referenced vertices only and the others are written back unchanged, keeping the vertex
order and count for a vertex-for-vertex comparison."""

import sys
import time

import numpy as np
import pymeshlab

ms = pymeshlab.MeshSet()
ms.load_new_mesh(sys.argv[1])
vertices = ms.current_mesh().vertex_matrix().copy()
faces = ms.current_mesh().face_matrix().copy()
used = np.unique(faces)
index = np.full(len(vertices), -1)
index[used] = np.arange(len(used))
work = pymeshlab.MeshSet()
work.add_mesh(pymeshlab.Mesh(vertex_matrix=vertices[used], face_matrix=index[faces]))
start = time.perf_counter()
work.apply_coord_two_steps_smoothing()
took = time.perf_counter() - start
vertices[used] = work.current_mesh().vertex_matrix()
with open(sys.argv[2], "w") as out:
    out.write(f"OFF\n{len(vertices)} {len(faces)} 0\n")
    np.savetxt(out, vertices, fmt="%.17g")
    np.savetxt(out, np.hstack([np.full((len(faces), 1), 3), faces]), fmt="%d")
print(took)
