"""pcs: code-generated NMPC for automotive air conditioning.

The import root ``pcs`` maps onto the design card's folders:

========================  ==================  ==========================================
import name               folder              contents
========================  ==================  ==========================================
``pcs``                   ``pcs/``            command line, paths, domain exceptions, atomic outputs
``pcs.eval``              ``pcs/eval/``       evaluation tools: bench, agreement, replay, peer, ...
``pcs.design``            ``design/``         field table, control model, problem description, reference
``pcs.codegen``           ``codegen/``        problem description -> ``c_generated/``
``pcs.bindings``          ``bindings/``       cffi wrapper of the compiled controller, callback backend
``pcs.plant``             ``plant/``          physics-based A/C plant, drive cycles, simplified plant
``pcs.hil``               ``hil/``            HIL loop: estimator, previews, adapter, log, faults, report
========================  ==================  ==========================================
"""

__all__ = ["__version__"]

__version__ = "0.1.0"
