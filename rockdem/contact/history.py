"""Contact history carried from one detection to the next by a persistent key.

The key of a contact is (pair code, corner): the pair of pieces and the global index of the
corner that touches. Both the previous and the new contact lists are sorted by that key, so the
transfer is one linear merge, O(n_contacts), with no hashing.

The contacted *feature* (edge or corner of B) is deliberately not part of the key: rounded
pieces have a smooth boundary, so a corner that slides off an edge onto the rounded corner of B
and on to the next edge stays the same physical contact and keeps its shear stress, shear
displacement, state and failure flag (UDEC keys by corner–edge and loses history there).
"""

from __future__ import annotations

from numba import njit

from rockdem.core.layout import CF_FAILED, CI_PAIR, CI_VERTEX


@njit(cache=True)
def carry_history(
    n_old, cint_old, chist_old, cflag_old, n_new, cint_new, chist_new, cflag_new, born_failed
):
    """Copy history rows of persisting contacts and initialise new ones.

    Parameters
    ----------
    n_old, n_new : int
        Valid rows of the previous and the new contact arrays.
    cint_old, chist_old, cflag_old : previous contact arrays (read)
    cint_new, chist_new, cflag_new : new contact arrays (history written)
    born_failed : int
        Failed flag of contacts that did not exist before: 0 at the first detection of a run
        (contacts present at the start are intact), 1 afterwards (newly formed contacts have no
        cohesion or tensile bond: residual strength).

    Returns
    -------
    int
        Number of contacts that persisted.
    """
    i = 0
    kept = 0
    width = chist_new.shape[1]
    for j in range(n_new):
        pj = cint_new[j, CI_PAIR]
        vj = cint_new[j, CI_VERTEX]
        while i < n_old and (
            cint_old[i, CI_PAIR] < pj
            or (cint_old[i, CI_PAIR] == pj and cint_old[i, CI_VERTEX] < vj)
        ):
            i += 1
        if i < n_old and cint_old[i, CI_PAIR] == pj and cint_old[i, CI_VERTEX] == vj:
            for c in range(width):
                chist_new[j, c] = chist_old[i, c]
            cflag_new[j, 0] = cflag_old[i, 0]
            cflag_new[j, 1] = cflag_old[i, 1]
            kept += 1
        else:
            for c in range(width):
                chist_new[j, c] = 0.0
            cflag_new[j, 0] = 0
            cflag_new[j, CF_FAILED] = born_failed
    return kept
