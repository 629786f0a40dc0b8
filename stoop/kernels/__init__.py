"""The batch kernels: the packing contract, the scalar and lanes drivers, their scope.

stoop.kernel is the entry point (`run_batch(..., kernel=)`, `trace`); this package holds
what it dispatches to. Importing it imports no driver.
"""
