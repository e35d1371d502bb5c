"""The systems of the book, each declared once as a :class:`flatnr.FlatModel`.

The paper's :mod:`~flatnr.models.unicycle` and :mod:`~flatnr.models.bicycle` (§IV); the
rear-axle :mod:`~flatnr.models.kinematic_bicycle` of the senior author's safety code; and the
chapters' own systems: :mod:`~flatnr.models.kincar` (python-control's kinematic car),
:mod:`~flatnr.models.pvtol` (the planar quadrotor), :mod:`~flatnr.models.trailer` (the
unicycle with a trailer) and :mod:`~flatnr.models.commonroad` (CommonRoad's single-track
vehicle as a plant).
"""
