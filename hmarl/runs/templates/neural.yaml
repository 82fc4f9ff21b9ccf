  neural:
    gamma: 0.99   # discount per primitive step
    encoding: one_hot   # a one-hot code per variable of the subtask's state
    hidden: [64]   # hidden layer widths
    head: factored   # Q(s, v, nv) = Q_v(s, v) + Q_nv(s, nv)
    optimizer: adam   # adam or sgd
    lr: 0.001   # learning rate
    batch_size: 64   # transitions per update
    buffer_size: 50000   # replay buffer, per subtask
    learning_starts: 500   # transitions stored before the first update
    update_every: 4   # transitions between updates
    target: soft   # a Polyak-averaged target network
    target_rate: 0.01   # its rate
    epsilon: 0.01   # exploration rate
