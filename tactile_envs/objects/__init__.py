"""Object library: procedural shapes, mugs, mesh loading and ground truth."""
