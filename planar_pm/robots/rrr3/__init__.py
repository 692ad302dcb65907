"""The paper's 3-RRR kind: parameters, URDF, closed-form kinematics, the paper's formulas.

* :mod:`~planar_pm.robots.rrr3.params`: :class:`~planar_pm.RRR3Params` (Table 1);
* :mod:`~planar_pm.robots.rrr3.urdf`: the URDF of the equivalent open chain;
* :mod:`~planar_pm.robots.rrr3.kinematics`: eqs. 1-7 in closed form (scalar);
* :mod:`~planar_pm.robots.rrr3.analytic`: the hand-derived model of eqs. 8-27,
  printed and corrected (the errata of ``docs/errata.md``), a fast path and a
  reference of this kind;
* :mod:`~planar_pm.robots.rrr3.robot`: :class:`~planar_pm.RRR3Robot`, the kind on
  the generic core.
"""
