"""Experiments: plans of runs over seeds, the engines that run them, and the reports they write.

- `plan`: a plan's learners and seeds, its jobs, its run directories, its plan file;
- `engine`: this process or a process pool; `cluster`: Ray;
- `stats`: the paper's measure, intervals over seeds, paired gains; `report`: what the reports share;
- the views: `compare`, `reproduce` (the paper's experiment) and `study` (every reading), each a plan and a
  report.
"""
