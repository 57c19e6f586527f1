"""Finite elements: planar Euler-Bernoulli beam elements and their matrices."""
