"""Scenes: procedural meshes, mesh files, the shared real scenes, the G-buffer renderer."""
