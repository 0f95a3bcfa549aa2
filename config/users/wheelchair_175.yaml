# A 1.75 m wheelchair user (seat 0.485 m): cannot bring the head closer than 0.9 m to the
# robot, nor move it more than 0.2 m to their left (the paper's two constraints, section 4.1).
name: wheelchair_175
height: 1.75
posture: seated
seat_height: 0.485
start: [1.45, 0.0]
heading_degrees: 180
limits:
  - head.x > 0.9
  - head.y > -0.2
reaction_delay: 2.0
speed: 0.25                 # a manual wheelchair, repositioning carefully
arm_speed: 0.2
turn_speed: 25.0
accuracy: 0.015
tremor: 0.003
responds: true
attempt: 0.06
