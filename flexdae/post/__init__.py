"""After the run: results, energies and their balance, export of deformed meshes."""
