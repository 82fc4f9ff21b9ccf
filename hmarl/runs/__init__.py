"""The runs layer: one run of one learner. The experiment file (`config`), the run directory and its naming
(`directory`), checkpoints, TensorBoard (`monitor`), training with exact resume and K seeds in lock-step
(`training`), evaluation, and the factories that build a run's pieces from its settings (`factory`)."""
