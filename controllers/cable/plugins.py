"""The cable controllers as installed (the ``cablesim.controllers`` entry points): each one
wrapped by the snapped-cable recovery supervisor (controllers/cable/recovery_supervisor.py),
which adds the settings ``controller.recovery.*``. A controller of one's own is supervised the
same way: ``supervised(MyController)``."""

from controllers.cable.ctc_tdqp import CtcTdqpController
from controllers.cable.hold import HoldController
from controllers.cable.iol_lmpc import IolLmpcController
from controllers.cable.iol_pd import IolPdController
from controllers.cable.recovery_supervisor import supervised

Hold = supervised(HoldController)
IolLmpc = supervised(IolLmpcController)
IolPd = supervised(IolPdController)
CtcTdqp = supervised(CtcTdqpController)
