"""The narrow phase keeps a dilating joint's contact while its gap is below the detection
tolerance plus the contact's accumulated dilation (so dilation needs no tolerance tuning), and
only then: not for a joint that cannot dilate, not beyond the dilation, not without history."""

from __future__ import annotations

import numpy as np
import pytest

from rockdem.contact.narrowphase2d import detect_contacts_2d, detect_contacts_2d_kept
from rockdem.core.layout import CH_LAW, N_CGEO, N_CHIST, N_CINT
from rockdem.laws import get_law

GAP = 5e-4  # m, the walls' separation
TOL = 1e-4  # m, the detection tolerance
#: The members of the narrow phase's ``pieces`` tuple, in order.
PIECES = ("vertex_offsets", "piece_block", "rounding", "edge_joint", "block_material", "pair_joint")


def _row(name, **params):
    law = get_law(name)
    return law.law_id, law.pack(law.validate(params, "[[joint]] 'j'"))


BB = _row("barton-bandis", jrc=10.0, jcs=100e6, residual_friction=28.0, kni=1e10, vm=3e-4, ks=1e11)
COULOMB_FLAT = _row("coulomb", kn=1e10, ks=1e10, friction=30.0)
COULOMB_DILATANT = _row("coulomb", kn=1e10, ks=1e10, friction=30.0, dilation=5.0)


def _geometry():
    """Piece 0: the base [0, 1] × [−1, 0]; piece 1: a narrower block GAP above it (its two
    bottom corners face the base's top edge)."""
    base = [[0.0, -1.0], [1.0, -1.0], [1.0, 0.0], [0.0, 0.0]]
    top = [[0.2, GAP], [0.8, GAP], [0.8, 1.0 + GAP], [0.2, 1.0 + GAP]]
    core = np.array(base + top, dtype=float)
    return dict(
        pairs=np.array([[0, 1]], np.int64),
        n_pairs=1,
        core=core,
        vertex_offsets=np.array([0, 4, 8], np.int64),
        piece_block=np.array([0, 1], np.int64),
        rounding=np.zeros(2),
        edge_joint=np.full(8, -1, np.int64),
        block_material=np.zeros(2, np.int64),
        pair_joint=np.zeros((1, 1), np.int64),
    )


def _arrays(cap=16):
    return np.zeros((cap, N_CINT), np.int64), np.zeros((cap, N_CGEO))


def _detect(tol, old=None, law=BB):
    g = _geometry()
    cint, cgeo = _arrays()
    args = list(g.values()) + [tol, cint, cgeo]
    if old is None:
        n = detect_contacts_2d(*args)
    else:
        o_int, o_hist = old
        pieces = tuple(g[k] for k in PIECES)
        n = detect_contacts_2d_kept(
            g["pairs"], g["n_pairs"], g["core"], pieces, tol, cint, cgeo,
            (len(o_int), o_int, o_hist, np.array([law[0]]), law[1][None, :]),
        )  # fmt: skip
    return n, cint[:n], cgeo[:n]


def _old(dilation):
    n, cint, cgeo = _detect(10 * GAP)  # the contacts as they were, with a wide tolerance
    assert n == 2 and np.allclose(cgeo[:, 4], GAP)
    chist = np.zeros((n, N_CHIST))
    chist[:, CH_LAW] = dilation
    return cint.copy(), chist


def test_plain_detection_drops_the_contacts_beyond_the_tolerance():
    assert _detect(TOL)[0] == 0


def test_dilated_contacts_are_kept_with_their_keys():
    old = _old(1e-3)
    n, cint, cgeo = _detect(TOL, old)
    assert n == 2
    np.testing.assert_array_equal(cint, old[0])  # same pair, corner, feature: history carries
    assert np.allclose(cgeo[:, 4], GAP)


@pytest.mark.parametrize(
    ("dilation", "law", "kept"),
    [
        (GAP - TOL + 1e-6, BB, 2),  # gap < tolerance + dilation
        (GAP - TOL - 1e-6, BB, 0),  # just beyond
        (1e-3, COULOMB_FLAT, 0),  # ψ = 0: column CH_LAW is no dilation for this joint
        (1e-3, COULOMB_DILATANT, 2),
    ],
)
def test_kept_only_within_the_dilation_of_a_dilating_joint(dilation, law, kept):
    assert _detect(TOL, _old(dilation), law)[0] == kept


def test_no_previous_contacts_nothing_kept():
    empty = (np.zeros((0, N_CINT), np.int64), np.zeros((0, N_CHIST)))
    assert _detect(TOL, empty)[0] == 0
