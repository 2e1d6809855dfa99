"""cffi bindings of the generated controller (``pcs.bindings``)."""

from pcs.bindings.controller import BACKENDS, Controller, StepResult

__all__ = ["BACKENDS", "Controller", "StepResult"]
