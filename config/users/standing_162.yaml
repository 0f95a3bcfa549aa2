# The paper's shorter participant (1.62 m), standing, no limitations, starting out of reach.
name: standing_162
height: 1.62
posture: standing
start: [1.45, 0.0]          # hip centre in base (m); the robot is at the origin
heading_degrees: 180        # facing the robot
limits: []                  # hidden from the robot: what it must discover
reaction_delay: 1.5         # s to read Baxter's screen and start moving
speed: 0.3                  # m/s when repositioning near a robot (careful steps)
arm_speed: 0.25
turn_speed: 30.0            # degrees/s
accuracy: 0.01              # m, standard deviation of where they stop
tremor: 0.0
responds: true
attempt: 0.06               # m, the visible effort of a person blocked by a limitation
