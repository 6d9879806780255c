"""The planar loop's solvers: one loop, its curves of limiting equilibria, its branches and fold curve.

The loop's own modules (the layer's engine is :mod:`atl_ocp.ocp`; the racquet and the twisted
loop have theirs beside this package).
"""
