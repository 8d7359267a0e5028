"""Four-rooms: the env of a config (``env``), the spec (``spec``), the SARSA modules built from it
(``build``), the fused engine (``engine``) and its numba kernel (``kernel``)."""
