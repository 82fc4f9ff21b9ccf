  tabular:
    gamma: 0.99   # discount per primitive step (SMDP: gamma^tau over a child's tau steps)
    epsilon: 0.01   # exploration rate
    initial_q: 0.01   # every Q value before its first update
    alpha_schedule: visits   # alpha = 100 / (100 + visits of (s, a)): docs/learning.md
