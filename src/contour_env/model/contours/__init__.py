"""Task-space reference contours, their contour-error measures and joint-space references.

Conventions (SI units, positions in the arm's base frame, y up):

* A contour is a path *and* a timing law: ``reference(t)`` gives the desired tip position,
  velocity and acceleration ``(p_d, v_d, a_d)`` at time ``t`` in [0, ``duration_s``].
* Outside [0, ``duration_s``] every contour holds its end point: for ``t < 0`` the start point,
  for ``t > duration_s`` the final point, with ``v = a = 0`` in both cases. This holds for closed
  and periodic contours too (a circle does not keep going round after ``duration_s``).
  ``direction(t)`` and ``normal(t)`` keep the tangent of the nearest end (start or final).
* ``direction(t)`` is the unit tangent ``[cos theta, sin theta]`` of the reference motion and
  ``normal(t)`` its left normal ``[-sin theta, cos theta]``, the paper's cross-coupling operator
  ``[cx, cy]`` of eq. 40. For a polyline the tangent is that of the *active edge*, the edge the
  reference is on at ``t``; at an exact corner time it is the edge that starts there, and for
  ``t >= duration_s`` the last edge.
* ``estimate(t, p) = normal(t) . (p - p_d(t))`` is the paper's contour-error estimate (eq. 40):
  the signed distance from ``p`` to the tangent line through ``p_d(t)`` (for a sharp polyline,
  the line of the active edge). ``exact_error(p)`` is the
  exact signed shortest distance to the *whole* contour (NOTES.md item 10). Both are positive
  when ``p`` is to the LEFT of the direction of travel, so for a closed counter-clockwise
  contour positive means inside.
* Sharp polyline corners (NOTES.md item 11): the velocity jumps at a corner and the
  acceleration is 0 on every edge; the impulse in the acceleration at the corner is not
  represented. ``Polyline(..., corner_radius=r)`` rounds the corners instead (see there).

Every method that takes a time accepts a float (results of shape (2,) or ()) or a 1-D array of
shape (T,) (results of shape (T, 2) or (T,)), and is vectorised over ``t``.

The package is split by kind: :mod:`.base` (the :class:`Contour` base and the geometry
helpers), :mod:`.polyline` (:class:`Polyline`, :func:`paper_triangle`), :mod:`.curves`
(:class:`Circle`, :class:`ParametricCurve`, :class:`Lissajous`) and :mod:`.joints`
(:func:`joint_reference`, :func:`check_reachable`); every name is re-exported here.
"""

from contour_env.model.contours.base import Contour
from contour_env.model.contours.base import _left as _left  # used by contour_env.engine.tables
from contour_env.model.contours.base import _unit as _unit  # used by contour_env.engine.tables
from contour_env.model.contours.curves import Circle, Lissajous, ParametricCurve
from contour_env.model.contours.curves import CurveFunc as CurveFunc  # a type alias
from contour_env.model.contours.joints import check_reachable, joint_reference
from contour_env.model.contours.polyline import Polyline, paper_triangle

__all__ = [
    "Contour",
    "Polyline",
    "Circle",
    "ParametricCurve",
    "Lissajous",
    "paper_triangle",
    "joint_reference",
    "check_reachable",
]
