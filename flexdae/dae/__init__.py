"""The residual DAE: assembled arrays, the equations of motion (index 3 | GGL) and
their Jacobian, consistent initial values."""
