"""pcs: code-generated NMPC for automotive air conditioning.

The import root ``pcs`` maps onto the design card's folders:

========================  ==================  ==========================================
import name               folder              contents
========================  ==================  ==========================================
``pcs``                   ``pcs/``            command line, paths, domain exceptions
``pcs.design``            ``design/``         control model, problem description, reference
``pcs.codegen``           ``codegen/``        problem description -> ``c_generated/``
``pcs.bindings``          ``bindings/``       cffi wrapper of the compiled controller
``pcs.plant``             ``plant/``          physics-based A/C plant, drive cycles
========================  ==================  ==========================================
"""

__all__ = ["__version__"]

__version__ = "0.1.0"
