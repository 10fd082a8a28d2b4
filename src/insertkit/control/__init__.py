"""Controllers: accommodation (eq. 1), DMP, steady-state detection, insertion strategies.

Controllers talk to an :class:`insertkit.robot.Robot` and never import the simulator.
Submodules are imported explicitly (``from insertkit.control.dmp import CartesianDMP``)
so that importing one controller does not load the others.
"""
