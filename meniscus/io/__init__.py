"""Writers for frames, meshes and run summaries."""
