"""The domain layer: the declarative MSMDP hierarchy of the paper's section 2 (variables, actions, subtasks,
constraints, model transitions, reward), read from a domain file (`loader`, into `spec`), its conditions and
dynamics, the pure stepper of the call stack (`hierarchy`), the reachability search (`analysis`, `cache`), and
the baselines' gesture restrictions over it (`baselines`)."""
