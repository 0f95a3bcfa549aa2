# The paper's taller participant (1.83 m), standing, no limitations.
name: standing_183
height: 1.83
posture: standing
start: [1.45, 0.0]
heading_degrees: 180
limits: []
reaction_delay: 1.5
speed: 0.3
arm_speed: 0.25
turn_speed: 30.0
accuracy: 0.01
responds: true
