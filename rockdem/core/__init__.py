"""Definitions every layer shares, one of each: the exceptions (:mod:`rockdem.core.errors`),
the column layout of the contact and history arrays (:mod:`rockdem.core.layout`) and the codes
that cross module boundaries — solver status, block kinds (:mod:`rockdem.core.codes`).

Nothing here imports another part of rockdem: this is the bottom of the dependency direction
written in docs/architecture.md.
"""
