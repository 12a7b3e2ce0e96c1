"""The files ``rbt init DIR`` writes: a task to edit (an LTM template on rbt's shipped RBT, a scenario,
and a plugin with one sensed condition and one action)."""
