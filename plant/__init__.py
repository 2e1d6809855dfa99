"""Physics-based A/C plant standing in for Ford's ACSim (paper Sec. II, III-B, IV-B).

Modules: :mod:`~pcs.plant.params` (every parameter with its source),
:mod:`~pcs.plant.refrigerant` (CoolProp cycle), :mod:`~pcs.plant.cabin`,
:mod:`~pcs.plant.plant` (:class:`Plant`), :mod:`~pcs.plant.cycles`,
:mod:`~pcs.plant.benchmark`, :mod:`~pcs.plant.intake` (the intake door's economizer), :mod:`~pcs.plant.run`, :mod:`~pcs.plant.identify`,
:mod:`~pcs.plant.studies`, :mod:`~pcs.plant.cli`.

The plant never imports the controller (``pcs.design`` NLP/codegen/bindings).
"""

__all__ = []
