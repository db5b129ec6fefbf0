"""Dataset generation: procedural shapes, local meshes and synthetic rooms, with samples."""

GENERATOR_VERSION = "1.1"
