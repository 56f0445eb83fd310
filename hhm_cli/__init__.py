"""hhm: hybrid joint-Cartesian hand mapping (Meattini et al., IEEE RA-L 2021).

The package is laid out like the paper's Fig. 3: ``hands`` (description files) feeds
``kinematics`` (finger chains), which feeds ``workspace``/``hull``/``frames`` (the offline
build), stored by ``artifact`` and used online by ``ik`` and ``mapping``. The edges
(``csvio``, ``transport``, ``compare``) and ``cli`` sit on top.
"""

__version__ = "0.1.0"
