"""The MuJoCo plants, one contract (:class:`~quartercar_mj.plants.base.Plant`):

* :mod:`~quartercar_mj.plants.ideal`: the report's idealized quarter car (road an input);
* :mod:`~quartercar_mj.plants.contact`: a wheel of real radius rolling over road geometry
  (``contact``: rigid ring; ``contact-envelope``: radial-spring tire);
* :mod:`~quartercar_mj.plants.rig`: the 2-DOF laboratory test rig with its road shaker.
"""
