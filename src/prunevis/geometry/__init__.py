"""Distances for tool access: points and capsules against triangle meshes (a BVH per part, Open3D's
RaycastingScene, built on first use) and against solid conical frusta (closed form, KD-tree culling).

No Qt, no OpenGL; it imports only the model. Heavy libraries (open3d, scipy) load inside the functions.
"""
