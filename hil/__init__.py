"""Hardware-in-the-loop style validation: compiled controller + physics plant (``pcs.hil``)."""
