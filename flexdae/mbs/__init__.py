"""The multibody system: bodies, joints and drivers, applied forces, the model and its
state layout."""
