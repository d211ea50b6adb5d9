"""Controllers a user plugs in (ROS-free): the interface and the shipped laws.

``Controller`` is the interface (interface.py); ``ddarm simulate`` calls it in-process and
the ``controller`` node in the graph, with the same float64 inputs, so a class gives the
same bits in both. Shipped: ``paper`` (the paper's servo, Fig. 3, per joint) and
``computed_torque`` (section 6's model as a centralised law).
"""

from .interface import (  # noqa: F401
    SHIPPED,
    Controller,
    ControllerError,
    TickInputs,
    command_of,
    load_controller,
    make_controller,
    tick_inputs,
)
