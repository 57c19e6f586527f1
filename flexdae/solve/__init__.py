"""Time integration with SUNDIALS IDA (scikit-sundae): the only stage importing it."""
