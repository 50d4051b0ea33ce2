"""Slope loads of the explicit DEM solver: water pressure, rock bolts, base-motion records.

* :mod:`rockdem.interactions.water` — hydrostatic pressure below a phreatic surface, integrated
  exactly on every face of every free block (force, moment and its potential).
* :mod:`rockdem.interactions.bolts` — elastic–perfectly plastic bolts between two blocks.
* :mod:`rockdem.interactions.loads` — the one compiled call the DEM step makes, the arrays it needs
  and their construction from a :class:`~rockdem.model.model.Model`.
* :mod:`rockdem.interactions.records` — acceleration records from CSV files (``motion.record``).

Pseudo-static seismic coefficients (``[seismic]``) need no kernel: the model adds them to the
gravity vector.
"""
