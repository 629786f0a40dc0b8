"""@njit physics of one engagement, one module per block of the paper's Fig 2."""
