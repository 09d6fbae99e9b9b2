"""Training: MADDPG (``maddpg``), the curriculum scheduler (``curriculum``) and the loop (``trainer``)."""
