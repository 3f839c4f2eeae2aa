"""The installed controllers as the ``cablesim.controllers`` entry points name them: the robot
each drives and where its class is (:class:`cablesim.registry.LazyController`), so that
``cablesim list`` names them without importing their solver stacks."""

from cablesim.registry import LazyController

HOLD = LazyController("cable", "controllers.cable.plugins:Hold")
IOL_LMPC = LazyController("cable", "controllers.cable.plugins:IolLmpc")
IOL_PD = LazyController("cable", "controllers.cable.plugins:IolPd")
CTC_TDQP = LazyController("cable", "controllers.cable.plugins:CtcTdqp")
ZERO = LazyController("brachiation", "controllers.brachiation.zero:ZeroTorqueController")
NMPC = LazyController("brachiation", "controllers.brachiation.nmpc:NmpcController")
SWING_RTI = LazyController("brachiation", "controllers.brachiation.swing_rti:SwingRtiController")
SWING_LINE = LazyController("brachiation", "controllers.brachiation.swing_line:SwingLineController")
