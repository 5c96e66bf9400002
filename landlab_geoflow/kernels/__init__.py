"""Pure numba kernels: arrays in, arrays out; they know nothing of Landlab objects."""
