"""The math of the paper, free of any FMI library.

Modules, by the paper's terms: :mod:`.plant` (1), (2), (21); :mod:`.potential_field`
(7)-(10); :mod:`.planner` (3)-(6); :mod:`.eso_tuning` (12), (18), (19); :mod:`.fuzzy`
(Table I, Fig. 6); :mod:`.reference_filter` (15), (16); :mod:`.pifc` (17), Fig. 4;
:mod:`.disturbance` (20); :mod:`.paper_case` (section IV); :mod:`.closed_loop` Fig. 3
in one process.  The Intelligent Space (docs/intelligent_space.md): :mod:`.positioning`,
:mod:`.pedestrians`, :mod:`.online_planner`, :mod:`.clearance`, :mod:`.intelligent_space`.  Standard library only: these modules travel inside the FMUs.
"""
