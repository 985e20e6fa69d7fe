"""``mien dataset``: labelled synthetic faces rendered shard by shard, on local worker processes or a Ray
cluster.

``facecore.dataset`` says what image *i* is (a pure function of the spec and *i*); :mod:`.shard` renders
a shard's images and labels; :mod:`.store` writes shards atomically, verifies them for ``--resume`` and
merges the table; :mod:`.local` and :mod:`.cluster` schedule shards (and retry the shard of a worker
that dies).
"""
