"""Evaluation tools of the controller (``pcs.eval``).

``simple_loop`` (the closed loop on the simplified model, paper Sec. IV-A),
``agreement`` (compiled backends against the Python reference), ``bench``
(solve time and instruction counts), ``replay`` (recorded inputs through the
C replay driver, callgrind), ``peer`` (CasADi's own generated
``sqpmethod`` + ``qrqp``), ``qp_compare`` (the QP solver against DAQP),
``cases`` (``pcs mpc-solve``).
"""

__all__ = []
