# Dietterich's Taxi hierarchy (MAXQ, 2000) over gymnasium's Taxi-v4, in the domain format of the Quiz.
# Single-agent: the non-verbal slot holds only `None`. The dynamics and the reward are the environment's; the
# domain gives the state variables (decoded from Taxi's observation), the hierarchy and its constraints.
# Navigate(t) is one subtask per target t, each a child of both Get and Put.
domain: taxi
description: Pick a passenger up at one of four places and drop them at their destination.

environment:
  gymnasium: Taxi-v4
  observation: [taxi_row, taxi_col, passenger, destination]   # Taxi's ((row * 5 + col) * 5 + passenger) * 4 + destination
  actions: {south: 0, north: 1, east: 2, west: 3, pickup: 4, dropoff: 5}

variables:
  taxi_row: [0, 1, 2, 3, 4]
  taxi_col: [0, 1, 2, 3, 4]
  passenger: [R, G, Y, B, taxi]
  destination: [R, G, Y, B]

no_gesture: None
nonverbal_actions:
  None: no gesture (a single-agent domain)

verbal_actions:
  south: {say: "drives south"}
  north: {say: "drives north"}
  east: {say: "drives east"}
  west: {say: "drives west"}
  pickup: {say: "picks the passenger up"}
  dropoff: {say: "drops the passenger off"}

subtasks:
  root:
    id: [0, 0]
    variables: [passenger, destination]
    verbal: []
    nonverbal: [None]
    children: [get, put]
    terminal:
      any:
        - {passenger: R, destination: R}
        - {passenger: G, destination: G}
        - {passenger: Y, destination: Y}
        - {passenger: B, destination: B}
    constraints:
      - when: {passenger: [R, G, Y, B]}
        children: [get]
      - when: {passenger: taxi}
        children: [put]
  get:
    id: [1, 0]
    variables: [taxi_row, taxi_col, passenger]
    verbal: [pickup]
    nonverbal: [None]
    children: [navigate_R, navigate_G, navigate_Y, navigate_B]
    terminal: {passenger: taxi}
    constraints:
      - {when: {passenger: R, taxi_row: 0, taxi_col: 0}, verbal: [pickup]}
      - {when: {passenger: G, taxi_row: 0, taxi_col: 4}, verbal: [pickup]}
      - {when: {passenger: Y, taxi_row: 4, taxi_col: 0}, verbal: [pickup]}
      - {when: {passenger: B, taxi_row: 4, taxi_col: 3}, verbal: [pickup]}
      - {when: {passenger: R, taxi_row: {not: 0}}, children: [navigate_R]}
      - {when: {passenger: R, taxi_col: {not: 0}}, children: [navigate_R]}
      - {when: {passenger: G, taxi_row: {not: 0}}, children: [navigate_G]}
      - {when: {passenger: G, taxi_col: {not: 4}}, children: [navigate_G]}
      - {when: {passenger: Y, taxi_row: {not: 4}}, children: [navigate_Y]}
      - {when: {passenger: Y, taxi_col: {not: 0}}, children: [navigate_Y]}
      - {when: {passenger: B, taxi_row: {not: 4}}, children: [navigate_B]}
      - {when: {passenger: B, taxi_col: {not: 3}}, children: [navigate_B]}
  put:
    id: [1, 1]
    variables: [taxi_row, taxi_col, passenger, destination]
    verbal: [dropoff]
    nonverbal: [None]
    children: [navigate_R, navigate_G, navigate_Y, navigate_B]
    terminal:
      any:
        - {passenger: R, destination: R}
        - {passenger: G, destination: G}
        - {passenger: Y, destination: Y}
        - {passenger: B, destination: B}
    constraints:
      - {when: {passenger: taxi, destination: R, taxi_row: 0, taxi_col: 0}, verbal: [dropoff]}
      - {when: {passenger: taxi, destination: G, taxi_row: 0, taxi_col: 4}, verbal: [dropoff]}
      - {when: {passenger: taxi, destination: Y, taxi_row: 4, taxi_col: 0}, verbal: [dropoff]}
      - {when: {passenger: taxi, destination: B, taxi_row: 4, taxi_col: 3}, verbal: [dropoff]}
      - {when: {passenger: taxi, destination: R, taxi_row: {not: 0}}, children: [navigate_R]}
      - {when: {passenger: taxi, destination: R, taxi_col: {not: 0}}, children: [navigate_R]}
      - {when: {passenger: taxi, destination: G, taxi_row: {not: 0}}, children: [navigate_G]}
      - {when: {passenger: taxi, destination: G, taxi_col: {not: 4}}, children: [navigate_G]}
      - {when: {passenger: taxi, destination: Y, taxi_row: {not: 4}}, children: [navigate_Y]}
      - {when: {passenger: taxi, destination: Y, taxi_col: {not: 0}}, children: [navigate_Y]}
      - {when: {passenger: taxi, destination: B, taxi_row: {not: 4}}, children: [navigate_B]}
      - {when: {passenger: taxi, destination: B, taxi_col: {not: 3}}, children: [navigate_B]}
  navigate_R:
    id: [2, 0]
    variables: [taxi_row, taxi_col]
    verbal: [north, south, east, west]
    nonverbal: [None]
    terminal: {taxi_row: 0, taxi_col: 0}
    constraints:
      - {verbal: [north, south, east, west]}
  navigate_G:
    id: [2, 1]
    variables: [taxi_row, taxi_col]
    verbal: [north, south, east, west]
    nonverbal: [None]
    terminal: {taxi_row: 0, taxi_col: 4}
    constraints:
      - {verbal: [north, south, east, west]}
  navigate_Y:
    id: [2, 2]
    variables: [taxi_row, taxi_col]
    verbal: [north, south, east, west]
    nonverbal: [None]
    terminal: {taxi_row: 4, taxi_col: 0}
    constraints:
      - {verbal: [north, south, east, west]}
  navigate_B:
    id: [2, 3]
    variables: [taxi_row, taxi_col]
    verbal: [north, south, east, west]
    nonverbal: [None]
    terminal: {taxi_row: 4, taxi_col: 3}
    constraints:
      - {verbal: [north, south, east, west]}

reward:
  source: environment
