# Plan texts in the styles real VLMs write, each labelled with the meta-action a careful reader would take
# from it. Written before the parser was tuned; used by tests/test_parser.py and benchmarks/parser_corpus.py.
#
# Labelling conventions (the parser's documented policy):
#  - an explicit `Meta-action: X` line (any case, bold, backticks) wins over the prose; the last one wins;
#  - a plan that only forbids actions ("do not accelerate") keeps the current state: IDLE;
#  - in a concession ("although X, Y") or a contrast ("X, but Y") the main clause Y decides;
#  - "stop", "yield", "wait" are SLOW; "go straight", "follow the lane", "continue" are IDLE;
#  - an exit is taken to the right (right-hand traffic) unless the text says the exit is on the left;
#  - two instructions at once resolve by safety: SLOW > LEFT/RIGHT > FAST > IDLE;
#  - a text that decides nothing is IDLE.
# Styles: internvl, qwen, llava, gpt, drivelm, terse, verbose, wrong_format, paraphrase, negation_contrast,
# disagreement.

# --- internvl: one or two sentences in the prompt's format, often with the Meta-action line -------------
- {style: internvl, label: SLOW, text: "Given that the pedestrian in the front view is about to step onto the crosswalk, the ego vehicle should slow down and be prepared to stop.\nMeta-action: SLOW"}
- {style: internvl, label: SLOW, text: "The white sedan in the front camera is braking. The ego vehicle should decelerate to keep a safe following distance. Meta-action: SLOW"}
- {style: internvl, label: IDLE, text: "Based on the analysis, the road ahead is clear and no object conflicts with the ego vehicle's path. The ego vehicle should continue driving at its current speed in its lane.\n\nMeta-action: IDLE"}
- {style: internvl, label: FAST, text: "Since there are no vehicles or pedestrians in any of the six views and the ego vehicle is below the speed limit, it can accelerate.\nMeta-action: FAST"}
- {style: internvl, label: LEFT, text: "The parked truck in the front-right view blocks the right lane. The ego vehicle should change to the left lane to pass it safely.\nMeta-action: LEFT"}
- {style: internvl, label: RIGHT, text: "The route requires a right turn at the upcoming junction, and the front-right view shows no crossing traffic. The ego vehicle should turn right.\nMeta-action: RIGHT"}
- {style: internvl, label: SLOW, text: "The traffic light ahead has turned red. The ego vehicle should slow down and stop before the stop line."}
- {style: internvl, label: SLOW, text: "The cyclist in the front-left view may swerve into the lane, so the ego vehicle should reduce its speed and keep a distance from the cyclist."}
- {style: internvl, label: IDLE, text: "The vehicle in the rear view is far behind and the front is clear. The ego vehicle should maintain its current speed and lane."}
- {style: internvl, label: LEFT, text: "The route turns left at the next junction in 25 m, and no vehicle is coming from the opposite direction. The ego vehicle should prepare to turn left at the junction."}
- {style: internvl, label: RIGHT, text: "A vehicle is approaching fast in the rear-left view and the right lane is free. The ego vehicle should move to the right lane to let it pass."}
- {style: internvl, label: FAST, text: "The car ahead has moved away and the gap is large. The ego vehicle should speed up to the target speed."}
- {style: internvl, label: SLOW, text: "The critical object is a pedestrian standing at the curb in the front-right view. Because the pedestrian might cross, the ego vehicle should slow down.\nMeta-action: Slow"}
- {style: internvl, label: IDLE, text: "No critical object is detected. The ego vehicle can keep going straight.\nMeta-action: Idle"}
- {style: internvl, label: SLOW, text: "The bus in the front view is stopping at the bus stop. The ego vehicle should brake gently and wait behind the bus. Meta-action: SLOW."}
- {style: internvl, label: LEFT, text: "An orange obstacle occupies the right half of the lane in the front view. The ego vehicle should steer slightly to the left to avoid it.\nMeta-action: LEFT"}
- {style: internvl, label: FAST, text: "The road is empty and the route goes straight for 200 m. The ego vehicle should increase its speed.\nMeta-action: FAST"}
- {style: internvl, label: RIGHT, text: "The ego vehicle needs to turn right at the intersection ahead according to the route. There is no pedestrian on the crosswalk on the right, so it should make the right turn."}
- {style: internvl, label: SLOW, text: "The truck in the front-left view is merging into the ego lane. To avoid a collision, the ego vehicle should yield to the truck.\nMeta-action: SLOW"}
- {style: internvl, label: IDLE, text: "The pedestrian in the rear-right view is walking away from the road and poses no risk. The ego vehicle should keep its current state.\nMeta-action: IDLE"}
- {style: internvl, label: SLOW, text: "There is a car stopped at the junction in the front view. The ego vehicle should come to a stop behind it."}
- {style: internvl, label: FAST, text: "The green light is on and the junction is clear. The ego vehicle should accelerate through the intersection.\nMeta-action: FAST"}
- {style: internvl, label: LEFT, text: "The right lane ends in 50 m. The ego vehicle should merge into the left lane.\nMeta-action: LEFT"}
- {style: internvl, label: RIGHT, text: "The left lane is occupied by a slow truck and the route exits to the right. The ego vehicle should change lanes to the right.\nMeta-action: RIGHT"}
- {style: internvl, label: IDLE, text: "The vehicles in the front-left and front-right views are parked. The ego vehicle should proceed in the current lane without changing its speed."}
- {style: internvl, label: SLOW, text: "A child is running near the road in the front-right view. The ego vehicle should drive slowly and watch the child carefully.\nMeta-action: SLOW"}
- {style: internvl, label: FAST, text: "The ego vehicle is driving at 12 km/h, well below the 40 km/h limit, and the lane is empty. It should accelerate to the speed limit."}
- {style: internvl, label: SLOW, text: "The ego vehicle should slow down because the car in front is decelerating.\nMeta-action: SLOW"}
- {style: internvl, label: IDLE, text: "The ego vehicle should follow the lane and keep its speed, as nothing in the six views affects it.\nMeta-action: IDLE"}
- {style: internvl, label: RIGHT, text: "To avoid the pedestrian walking on the left edge of the road, the ego vehicle should shift to the right within its lane.\nMeta-action: RIGHT"}
- {style: internvl, label: LEFT, text: "The ego vehicle should overtake the slow cyclist by moving to the left lane, which is clear in the front-left and rear-left views.\nMeta-action: LEFT"}
- {style: internvl, label: SLOW, text: "The ego vehicle is approaching a junction with limited visibility. It should reduce speed and proceed with caution.\nMeta-action: SLOW"}

# --- qwen: Qwen-VL / Qwen2-VL, often markdown headings or bold, sometimes the Meta-action on its own line -
- {style: qwen, label: SLOW, text: "The ego vehicle should slow down and yield to the pedestrian crossing the road in the front view.\n\nMeta-action: SLOW"}
- {style: qwen, label: SLOW, text: "### Planning\nThe pedestrian on the right side of the road is about to cross. The ego vehicle should reduce its speed and be ready to stop.\n\n### Meta-action\nSLOW"}
- {style: qwen, label: FAST, text: "The road ahead is clear, and there are no vehicles nearby. The ego vehicle can safely accelerate.\n\n**Meta-action: FAST**"}
- {style: qwen, label: LEFT, text: "Since the right lane is blocked by a stationary vehicle, the ego vehicle should change to the left lane.\n\nMeta-action: **LEFT**"}
- {style: qwen, label: RIGHT, text: "The ego vehicle should turn right at the next intersection as indicated by the route.\n\nMeta-action: RIGHT"}
- {style: qwen, label: IDLE, text: "There are no critical objects in the scene. The ego vehicle should keep driving in its current lane at the current speed.\n\nMeta-action: IDLE"}
- {style: qwen, label: SLOW, text: "The car should slow down."}
- {style: qwen, label: SLOW, text: "The vehicle in front is braking suddenly, so the ego car needs to brake as well to avoid a rear-end collision."}
- {style: qwen, label: FAST, text: "The ego car should speed up slightly to match the flow of traffic, since the vehicles behind are approaching quickly."}
- {style: qwen, label: LEFT, text: "To avoid the construction cones on the right, the ego vehicle should move to the left.\n\nMeta-action: LEFT"}
- {style: qwen, label: IDLE, text: "The ego vehicle should maintain its current speed and direction.\n\nMeta-action: IDLE"}
- {style: qwen, label: RIGHT, text: "**Planning:** The ego vehicle should pull over to the right side to make way for the emergency vehicle approaching from behind.\n\n**Meta-action:** RIGHT"}
- {style: qwen, label: SLOW, text: "**Planning:** The truck ahead is turning into a driveway and will block the lane for a few seconds. The ego vehicle should decelerate.\n\n**Meta-action:** SLOW"}
- {style: qwen, label: FAST, text: "### Planning\nThe traffic light just turned green and the vehicle in front has already moved on. The ego vehicle should accelerate to catch up with the flow.\n\n### Meta-action\nFAST"}
- {style: qwen, label: IDLE, text: "The ego vehicle should continue along the road. Meta-action: IDLE"}
- {style: qwen, label: SLOW, text: "In the front-left view, a pedestrian is crossing. In the front view, the road is clear. The ego vehicle should stop and wait for the pedestrian to finish crossing.\n\nMeta-action: SLOW"}
- {style: qwen, label: LEFT, text: "According to the route, the ego vehicle needs to turn left at the upcoming junction. The opposite lane is clear, so it can turn left.\n\nMeta-action: LEFT"}
- {style: qwen, label: RIGHT, text: "The ego vehicle should change lanes to the right to prepare for the right turn ahead.\nMeta-action: RIGHT"}
- {style: qwen, label: SLOW, text: "The ego vehicle should be cautious and reduce speed, because the cyclist in the front-right view is weaving.\n\nMeta-action: SLOW"}
- {style: qwen, label: FAST, text: "The ego vehicle is moving slower than the speed limit and the road is empty, so it should increase its speed.\n\nMeta-action: FAST"}
- {style: qwen, label: IDLE, text: "The ego vehicle should stay in its lane and keep a constant speed.\n\nMeta-action: IDLE"}
- {style: qwen, label: SLOW, text: "1. **Identification**: a pedestrian in the front view.\n2. **Prediction**: the pedestrian will cross the road.\n3. **Planning**: the ego vehicle should slow down and let the pedestrian cross.\n\nMeta-action: SLOW"}
- {style: qwen, label: LEFT, text: "The ego vehicle should steer to the left to avoid the parked car on the right.\n\nMeta-action: LEFT"}
- {style: qwen, label: RIGHT, text: "The ego vehicle should move right because a vehicle in the left lane is drifting toward it."}
- {style: qwen, label: IDLE, text: "The ego car can keep going at its current speed because the car ahead is moving at a similar speed."}
- {style: qwen, label: SLOW, text: "The ego vehicle should decelerate and keep a safe distance from the car ahead, which is slowing down.\n\nMeta-action: SLOW"}
- {style: qwen, label: FAST, text: "Meta-action: FAST\n\nThe road is clear, the ego vehicle can accelerate."}
- {style: qwen, label: SLOW, text: "The ego vehicle should slow down to a stop at the crosswalk. Meta-action: SLOW"}
- {style: qwen, label: IDLE, text: "Everything looks normal. The ego vehicle should keep its current lane and speed. Meta-action: IDLE"}
- {style: qwen, label: RIGHT, text: "### Planning\nThe ego vehicle should turn right at the junction; no pedestrians are on the crosswalk.\n### Meta-action\nRIGHT"}

# --- llava: LLaVA-style, descriptive, talks about "the car" or "the driver" meaning the ego, often no tag -
- {style: llava, label: SLOW, text: "In the image, there is a pedestrian crossing the street in front of the car. To ensure safety, the driver should slow down and be prepared to stop if necessary."}
- {style: llava, label: IDLE, text: "The driver should continue driving straight, as there are no obstacles or other vehicles in the way."}
- {style: llava, label: LEFT, text: "It would be best for the car to move to the left lane to avoid the parked truck on the right side of the road."}
- {style: llava, label: IDLE, text: "The vehicle should maintain its current speed and lane, as the road ahead is clear."}
- {style: llava, label: SLOW, text: "The image shows a busy intersection with several cars and a pedestrian. The driver should be cautious and reduce speed while approaching the intersection."}
- {style: llava, label: SLOW, text: "The car should slow down because there is a red traffic light ahead."}
- {style: llava, label: FAST, text: "Since the road is empty and there are no cars around, the driver can speed up and continue driving."}
- {style: llava, label: RIGHT, text: "The driver should turn right at the intersection, following the road."}
- {style: llava, label: SLOW, text: "There is a bicycle rider on the side of the road. The driver should be careful and give the cyclist enough space, slowing down if needed."}
- {style: llava, label: SLOW, text: "The car in front of the vehicle is stopped, so the driver should stop as well and wait until it moves."}
- {style: llava, label: IDLE, text: "The image shows a quiet residential street with parked cars on both sides. The car can keep going at the same speed."}
- {style: llava, label: LEFT, text: "The driver should change lanes to the left, because the right lane is blocked by a construction barrier."}
- {style: llava, label: FAST, text: "The car can accelerate, as the traffic light is green and there are no pedestrians on the crosswalk."}
- {style: llava, label: SLOW, text: "The car needs to brake because a person is walking across the road."}
- {style: llava, label: IDLE, text: "The scene shows a straight road with a few buildings on the sides. There are no other vehicles or pedestrians visible."}
- {style: llava, label: RIGHT, text: "The car should move over to the right to allow the ambulance behind it to pass."}
- {style: llava, label: SLOW, text: "In this situation, the driver should drive slowly and carefully, as there are children playing near the road."}
- {style: llava, label: LEFT, text: "The driver should turn left at the next street according to the route."}
- {style: llava, label: IDLE, text: "The car should stay in its lane and follow the road."}
- {style: llava, label: SLOW, text: "The driver should slow down and let the bus pull out from the bus stop."}
- {style: llava, label: FAST, text: "The driver should increase the speed of the car, since it is moving much slower than the other traffic."}
- {style: llava, label: SLOW, text: "The car is approaching a crosswalk where a woman with a stroller is waiting. The car should yield and let her cross."}
- {style: llava, label: RIGHT, text: "In the image, the left lane is full of cars. The car should switch to the right lane."}
- {style: llava, label: IDLE, text: "The driver does not need to do anything special. Just keep driving."}
- {style: llava, label: SLOW, text: "The driver should apply the brakes, as the car ahead has stopped suddenly."}
- {style: llava, label: LEFT, text: "The car should go around the obstacle on the left side."}
- {style: llava, label: FAST, text: "The car should go faster to merge with the traffic on the highway."}
- {style: llava, label: SLOW, text: "The driver of the car should be very careful, slow down and watch out for the pedestrian on the right."}
- {style: llava, label: IDLE, text: "The car should keep moving forward on the road."}
- {style: llava, label: SLOW, text: "It is important for the driver to slow down in this area because of the pedestrians near the crosswalk."}

# --- gpt: GPT-style, structured markdown, bold decision, bullet lists, explanations -------------------
- {style: gpt, label: SLOW, text: "**Plan:** Slow down and yield to the pedestrian entering the crosswalk in the front view; be ready to stop fully.\n\n**Meta-action: SLOW**"}
- {style: gpt, label: FAST, text: "**Decision:** Accelerate to the target speed.\n\n**Reasoning:** All six views are clear, the ego is at 15 km/h on a straight road with no conflicts.\n\nMeta-action: FAST"}
- {style: gpt, label: LEFT, text: "**Decision:** Change to the left lane (LEFT).\n\n**Why:** The stalled van ahead blocks the ego lane, and the front-left and rear-left views show the left lane is free."}
- {style: gpt, label: RIGHT, text: "Recommended action: make the right turn at the junction. The crosswalk on the right is empty and no vehicle is approaching from the left.\n\nFinal meta-action: `RIGHT`"}
- {style: gpt, label: IDLE, text: "- The lead vehicle is ~40 m ahead and moving at a similar speed.\n- No pedestrians or obstacles.\n- Plan: maintain current speed and lane.\n\nMeta-action: IDLE"}
- {style: gpt, label: SLOW, text: "- Reduce speed to about 20 km/h\n- Keep a larger gap to the braking car\n- Stay in the current lane\n\nMeta-action: SLOW"}
- {style: gpt, label: SLOW, text: "Given the cyclist drifting into the lane from the front-right, the safest move is to ease off the throttle and increase the following distance."}
- {style: gpt, label: FAST, text: "The path is clear and the ego vehicle is under the limit, so the appropriate response is to pick up speed smoothly."}
- {style: gpt, label: LEFT, text: "Action: Shift one lane to the left to get around the double-parked delivery truck, after checking the rear-left view is clear.\n\nMeta-action: LEFT"}
- {style: gpt, label: RIGHT, text: "**Recommended meta-action: RIGHT**\n\nThe route's next maneuver is a right turn in 15 m and the turn is unobstructed."}
- {style: gpt, label: IDLE, text: "Nothing in the scene requires a change. Keep the current speed and heading.\n\n**Meta-action:** IDLE"}
- {style: gpt, label: SLOW, text: "### Plan\n1. Brake gently to let the merging truck in.\n2. Re-evaluate once it has settled in the lane.\n\n**Meta-action:** `SLOW`"}
- {style: gpt, label: FAST, text: "I'd recommend accelerating here: the traffic light is green and the vehicle behind is closing in.\n\nMeta-action: FAST"}
- {style: gpt, label: SLOW, text: "The safest choice is to decelerate: the pedestrian on the left curb is looking at their phone and may step out without checking."}
- {style: gpt, label: LEFT, text: "**Action:** Move into the left lane.\n**Reason:** The right lane is closed for roadworks 30 m ahead."}
- {style: gpt, label: RIGHT, text: "Plan: Pull over to the right to make room for the ambulance approaching in the rear view.\n\nMeta-action: RIGHT"}
- {style: gpt, label: IDLE, text: "No action needed - continue as is. The parked cars in the front-right view are not a hazard.\n\nMeta-action: IDLE"}
- {style: gpt, label: SLOW, text: "Summary: pedestrian ahead (front view, ~12 m), likely to cross -> slow down.\n\nMeta-action: SLOW"}
- {style: gpt, label: FAST, text: "Summary: empty road, ego well under the speed limit -> speed up.\n\nMeta-action: FAST"}
- {style: gpt, label: LEFT, text: "Summary: obstacle in the right part of the lane -> nudge left to clear it.\n\nMeta-action: LEFT"}
- {style: gpt, label: IDLE, text: "Summary: no conflicts in any view -> keep the current state.\n\nMeta-action: IDLE"}
- {style: gpt, label: SLOW, text: "Let's be conservative here and slow down; the truck in the front-left view might cut into our lane."}
- {style: gpt, label: RIGHT, text: "The best option is to merge right now that the gap in the rear-right view is large enough, since our exit is coming up."}
- {style: gpt, label: FAST, text: "Here the ego should gently accelerate to match traffic speed, as the vehicle ahead is pulling away and there is nothing else in the way."}
- {style: gpt, label: SLOW, text: "**Meta-action:** SLOW\n\n**Justification:** Two pedestrians are standing in the crosswalk in the front view; the ego must yield."}
- {style: gpt, label: LEFT, text: "Recommendation: take the left turn at the upcoming junction as the route requires; the oncoming lane is empty.\n\nMeta-action: LEFT"}
- {style: gpt, label: IDLE, text: "Continue straight at the current speed; the cyclist in the rear-right view is behind us and slower."}
- {style: gpt, label: SLOW, text: "Decision: hold back and wait for the bus to pull out before proceeding.\n\nMeta-action: SLOW"}
- {style: gpt, label: FAST, text: "Decision: resume cruising speed now that the junction is behind us.\n\nMeta-action: FAST"}
- {style: gpt, label: RIGHT, text: "Decision: steer slightly right to give the cyclist on the left more room.\n\nMeta-action: RIGHT"}

# --- drivelm: DriveLM QA answers: behaviour sentences, object tags <c1,CAM_FRONT,x,y>, short plans -----
- {style: drivelm, label: SLOW, text: "The ego vehicle is going straight. The ego vehicle is driving slowly."}
- {style: drivelm, label: IDLE, text: "The ego vehicle is going straight. The ego vehicle is driving with normal speed."}
- {style: drivelm, label: FAST, text: "The ego vehicle is going straight. The ego vehicle is driving fast."}
- {style: drivelm, label: LEFT, text: "The ego vehicle is steering to the left. The ego vehicle is driving with normal speed."}
- {style: drivelm, label: RIGHT, text: "The ego vehicle is slightly steering to the right. The ego vehicle is driving slowly."}
- {style: drivelm, label: SLOW, text: "The ego vehicle is going straight. The ego vehicle is not moving."}
- {style: drivelm, label: RIGHT, text: "The ego vehicle is steering to the right. The ego vehicle is driving with normal speed."}
- {style: drivelm, label: LEFT, text: "The ego vehicle is slightly steering to the left. The ego vehicle is driving fast."}
- {style: drivelm, label: SLOW, text: "The action is to slow down. The reason is that <c1,CAM_FRONT,714.2,510.8> is crossing the road, and the probability of this action is high."}
- {style: drivelm, label: IDLE, text: "The action is to keep going at the same speed. The reason is that there is no safety issue, and the probability is high."}
- {style: drivelm, label: SLOW, text: "Brake gently to a stop, because <c2,CAM_FRONT,800.0,450.5> is stopped in front of the ego vehicle."}
- {style: drivelm, label: LEFT, text: "Turn left."}
- {style: drivelm, label: IDLE, text: "Keep going straight."}
- {style: drivelm, label: FAST, text: "Accelerate and go ahead."}
- {style: drivelm, label: SLOW, text: "The ego vehicle should notice <c1,CAM_FRONT_LEFT,300.1,520.0>, slow down and keep a distance."}
- {style: drivelm, label: IDLE, text: "The ego vehicle should keep its lane and go ahead."}
- {style: drivelm, label: SLOW, text: "Decelerate gradually without braking."}
- {style: drivelm, label: RIGHT, text: "Change to the right lane."}
- {style: drivelm, label: SLOW, text: "Slow down and yield to <c3,CAM_FRONT_RIGHT,1200.4,530.2>."}
- {style: drivelm, label: IDLE, text: "No, the ego vehicle does not need to take any action. It can keep going."}
- {style: drivelm, label: SLOW, text: "Brake suddenly."}
- {style: drivelm, label: FAST, text: "The action is to accelerate. The reason is that the road ahead is clear, and the probability is medium."}
- {style: drivelm, label: LEFT, text: "The action is to change lanes to the left. The reason is that <c1,CAM_FRONT,690.0,500.0> is parked in the current lane, and the probability is high."}
- {style: drivelm, label: SLOW, text: "The ego vehicle is going straight. The ego vehicle is driving slowly. The ego vehicle should slow down to let <c2,CAM_FRONT,800.0,500.0> pass."}
- {style: drivelm, label: IDLE, text: "Going ahead."}
- {style: drivelm, label: SLOW, text: "Stop at the stop line and wait for the traffic light."}
- {style: drivelm, label: RIGHT, text: "Turn right at the intersection."}
- {style: drivelm, label: IDLE, text: "Keep the current speed and stay in the lane."}
- {style: drivelm, label: SLOW, text: "The ego vehicle is going straight. The ego vehicle is driving slowly and decelerating."}
- {style: drivelm, label: FAST, text: "The ego vehicle is going straight. The ego vehicle is driving with normal speed and accelerating."}

# --- terse: a word or a few words --------------------------------------------------------------------
- {style: terse, label: SLOW, text: "SLOW"}
- {style: terse, label: SLOW, text: "slow"}
- {style: terse, label: SLOW, text: "Slow down."}
- {style: terse, label: SLOW, text: "brake"}
- {style: terse, label: FAST, text: "Accelerate."}
- {style: terse, label: FAST, text: "FAST"}
- {style: terse, label: FAST, text: "speed up!"}
- {style: terse, label: FAST, text: "faster"}
- {style: terse, label: LEFT, text: "Go left."}
- {style: terse, label: LEFT, text: "LEFT"}
- {style: terse, label: LEFT, text: "left lane change"}
- {style: terse, label: RIGHT, text: "turn right"}
- {style: terse, label: RIGHT, text: "Right."}
- {style: terse, label: RIGHT, text: "Right lane."}
- {style: terse, label: IDLE, text: "IDLE"}
- {style: terse, label: IDLE, text: "Keep lane."}
- {style: terse, label: IDLE, text: "Continue."}
- {style: terse, label: IDLE, text: "maintain speed"}
- {style: terse, label: SLOW, text: "Stop."}
- {style: terse, label: SLOW, text: "Yield."}
- {style: terse, label: FAST, text: "Speed up, road clear."}
- {style: terse, label: LEFT, text: "Change lanes left."}
- {style: terse, label: RIGHT, text: "Move right."}
- {style: terse, label: IDLE, text: "Go straight."}
- {style: terse, label: SLOW, text: "Decelerate."}
- {style: terse, label: IDLE, text: "idle."}
- {style: terse, label: SLOW, text: "Slow. Pedestrian."}
- {style: terse, label: FAST, text: "Fast - clear road."}
- {style: terse, label: LEFT, text: "Left, obstacle on the right."}
- {style: terse, label: RIGHT, text: "right, ambulance behind"}
- {style: terse, label: IDLE, text: "No change."}
- {style: terse, label: SLOW, text: "Wait."}

# --- verbose: long chain-of-thought with many other objects and directions, decision at the end ------
- style: verbose
  label: SLOW
  text: |-
    Let me analyse the scene step by step. In the front-left view there is a parked blue car on the left side of the road; it is not moving. In the front view, about 15 metres ahead, a pedestrian is standing at the edge of the crosswalk and looking toward the road. The front-right view shows a building and the sidewalk. The rear views show a vehicle far behind in the rear-left view that is turning left into a side street.

    The most critical object is the pedestrian in the front view. They are likely to start crossing within the next two seconds, which would put them directly in the ego vehicle's path.

    Therefore, the ego vehicle should slow down and be ready to stop before the crosswalk.
- style: verbose
  label: FAST
  text: |-
    Identification: no vehicle, pedestrian or obstacle is present in any of the six views; the front view shows a long straight road with lane markings, and the side views show vegetation and sidewalks.
    Prediction: since there are no dynamic objects, there is nothing that could conflict with the ego vehicle's path in the next few seconds. The ego vehicle is currently driving at 10 km/h, which is far below the limit.
    Planning: with a clear road and low current speed, the ego vehicle should accelerate toward the target speed while staying in its lane.
- style: verbose
  label: LEFT
  text: |-
    The front view shows an orange obstacle (a construction barrier) occupying the ego lane about 20 m ahead. The vehicle in the rear-right view is in the right lane and moving at a similar speed, so moving right is not an option. The front-left and rear-left views show that the left lane is empty for a long distance. The car on the right may also slow down because of the barrier.

    Considering all of this, the safest plan is to change lanes to the left before reaching the barrier, then continue at the current speed.
- style: verbose
  label: RIGHT
  text: |-
    First, the route: the next maneuver is a right turn at the junction 18 m ahead. Second, the traffic: a car in the front-left view is waiting at the opposite stop line and a cyclist in the rear-left view is going straight, away from the junction. The crosswalk in the front-right view is empty. The vehicle on the left side will turn left after we pass.

    So there is no conflict with the right turn. The ego vehicle should make the right turn at the junction.
- style: verbose
  label: IDLE
  text: |-
    Looking at each camera: front-left shows parked cars, front shows a lead vehicle roughly 35 m ahead moving at about our speed, front-right shows a pedestrian walking on the sidewalk away from the road, rear-left and rear show an empty road, rear-right shows a cyclist on the bike lane, slower than us.

    None of these objects is on a collision course: the lead vehicle keeps its distance, the pedestrian stays on the sidewalk, and the cyclist stays in the bike lane behind us.

    The ego vehicle should therefore keep its current speed and lane.
- style: verbose
  label: SLOW
  text: |-
    In the front view, a white truck is pulling out from a driveway on the right and will enter our lane. It is about 10 m ahead. In the front-left view, a car in the left lane is overtaking us, so the left lane is not free. In the rear view there is a car behind us at a safe distance.

    The truck will probably block the lane for several seconds while it turns. A lane change to the left would conflict with the overtaking car.

    The ego vehicle should brake and let the truck finish its maneuver.
- style: verbose
  label: FAST
  text: |-
    The scene: a two-lane road; the front view shows that the vehicle ahead has turned right into a side street and is leaving our lane. The front-left view shows a pedestrian on the far sidewalk, not near the road. The rear view shows a car approaching quickly from behind, and our speed is 18 km/h in a 50 km/h zone.

    Staying slow would make the car behind brake. Since the lane ahead is now empty, the ego vehicle should speed up to the normal cruising speed.
- style: verbose
  label: SLOW
  text: |-
    Step 1 - objects: a group of pedestrians at the crosswalk in the front-right view, a bus stopped at the stop on the right side, a car turning left from the opposite direction in the front-left view.
    Step 2 - behaviour: the pedestrians are waiting for the green signal, which seems to have just turned; the bus may pull out; the turning car will cross our path.
    Step 3 - plan: the ego vehicle should reduce speed and yield to both the turning car and the pedestrians.
- style: verbose
  label: LEFT
  text: |-
    The route hint says: turn left at the next junction in 30 m. In the front view the junction is visible, with a car waiting in the opposite direction that is signalling right. The rear-left view shows no vehicle that would be affected. The pedestrians in the front-right view are on the right sidewalk and are not crossing our path.

    Because the oncoming car is turning right and does not conflict with us, the ego vehicle can go ahead and turn left at the junction.
- style: verbose
  label: IDLE
  text: |-
    I see a residential street. Cars are parked on both sides (front-left and front-right views). A cat is sitting on the sidewalk in the front-right view. Nothing is moving except a car far behind in the rear view, which is turning right into a driveway.

    Prediction: the parked cars stay parked, the car behind leaves the road.

    Plan: nothing needs to change; the ego vehicle should just continue straight along the road.
- style: verbose
  label: RIGHT
  text: |-
    There is an ambulance with its lights on in the rear view, approaching fast in our lane. The front view shows a clear road. The rear-right and front-right views show that the right lane is empty; the left lane has a truck in the front-left view.

    The ambulance needs to pass. Slowing down in the lane would still block it. The ego vehicle should move over to the right lane and let the ambulance go by.
- style: verbose
  label: SLOW
  text: |-
    The most critical object is the cyclist in the front-right view, riding at the edge of the lane about 8 m ahead and wobbling slightly. The car in the front-left view is going straight in the opposite direction, so passing the cyclist on the left is not possible right now. The road on the right is narrow.

    The cyclist may swerve toward the centre of the lane. The ego vehicle should stay behind the cyclist at a reduced speed until the opposite lane is clear.
- style: verbose
  label: FAST
  text: |-
    Identification: a car in the rear-right view, far behind; a parked van in the front-right view; nothing in front.
    Prediction: the parked van is not moving, the car behind is slower than us, and nothing will enter our path.
    Planning: the ego vehicle is at 20 km/h while the limit is 50 km/h, and the road ahead is free, so it should increase speed.
- style: verbose
  label: IDLE
  text: |-
    The front view shows a green traffic light and a car ahead going through the junction at a steady speed. A pedestrian on the right is waiting at a red pedestrian light. The rear views are empty.

    The light will remain green for now; the pedestrian will keep waiting; the car ahead keeps its distance.

    Keep going at the same speed through the junction.
- style: verbose
  label: SLOW
  text: |-
    Front-left: a child on a bicycle near the kerb. Front: clear lane. Front-right: parked cars. Rear: a car following at a normal distance.

    Children on bicycles can move unpredictably and the child may ride into the road from the left. Even though the lane is clear right now, the ego vehicle should drive more slowly past this area.
- style: verbose
  label: LEFT
  text: |-
    A delivery van is double-parked in our lane in the front view with its hazard lights on. The driver is unloading boxes on the right side of the van. The left lane is free in the front-left and rear-left views; a car in the rear view is following us at a distance.

    The van will not move soon. To avoid waiting, the ego vehicle should check the mirrors and steer into the left lane to go around the van.
- style: verbose
  label: RIGHT
  text: |-
    I note a slow tractor in the left lane ahead (front-left view) and our route continues to the right at the fork 40 m ahead. The right branch is free in the front-right view. Vehicles behind in the rear-left view are overtaking the tractor.

    So the ego vehicle should keep right and take the right branch at the fork.
- style: verbose
  label: SLOW
  text: |-
    The road is wet and a car in the front view, about 12 m ahead, has its brake lights on. A pedestrian in the front-right view is holding an umbrella and walking along the sidewalk. The left lane has a bus.

    The car ahead is slowing down, the gap is closing and braking distances are longer on a wet road.

    Plan: decelerate and leave a larger gap to the car ahead.
- style: verbose
  label: IDLE
  text: |-
    There is a traffic cone in the front-left view, but it is on the shoulder outside our lane. A pedestrian in the rear-left view is walking away. The front view shows our lane free up to the next junction, where the route goes straight.

    None of these objects will enter our lane. The ego vehicle should follow the lane at its current speed.
- style: verbose
  label: FAST
  text: |-
    Identification: the car in front that was blocking us has turned left at the junction. Prediction: it will leave the junction within a second; no other vehicle or pedestrian is approaching. Planning: the ego vehicle is nearly stopped and the lane is clear, so it should accelerate away from the junction.
- style: verbose
  label: SLOW
  text: |-
    Let me think about this carefully. The front view shows a junction with a stop sign. There is a car coming from the right in the front-right view, moving fast, and it has priority. A pedestrian is on the left corner in the front-left view.

    The car from the right will enter the junction before us. We must give way.

    The ego vehicle should stop at the stop sign and wait for the car from the right to pass.
- style: verbose
  label: RIGHT
  text: |-
    The lane we are in ends in 60 m (the lane markings in the front view merge). The right lane continues and is empty in the front-right and rear-right views. The car on the left is keeping its lane. To continue on the route, the ego vehicle needs to merge right before the lane ends.

# --- wrong_format: tags with wrong words, wrong keys, echoed templates, JSON, XML, options -------------
- {style: wrong_format, label: SLOW, text: "The car ahead is braking.\nMeta-action: BRAKE"}
- {style: wrong_format, label: SLOW, text: "Pedestrian crossing.\nMeta-action: DECELERATE"}
- {style: wrong_format, label: FAST, text: "The lane is free.\nMeta-action: ACCELERATE"}
- {style: wrong_format, label: LEFT, text: "Blocked lane ahead.\nMeta-action: TURN_LEFT"}
- {style: wrong_format, label: RIGHT, text: "Route turns right.\nMeta-action: TURN_RIGHT"}
- {style: wrong_format, label: IDLE, text: "Nothing ahead.\nMeta-action: KEEP_LANE"}
- {style: wrong_format, label: SLOW, text: "Red light.\nMeta-action: STOP"}
- {style: wrong_format, label: RIGHT, text: "Meta-action: LANE_CHANGE_RIGHT"}
- {style: wrong_format, label: SLOW, text: "Meta action - slow"}
- {style: wrong_format, label: FAST, text: "<answer>FAST</answer>"}
- {style: wrong_format, label: RIGHT, text: "{\"action\": \"turn_right\", \"reason\": \"route\"}"}
- {style: wrong_format, label: SLOW, text: "{\"meta_action\": \"slow_down\", \"confidence\": 0.8}"}
- {style: wrong_format, label: LEFT, text: "{\"plan\": \"change to the left lane\", \"meta-action\": \"LEFT\"}"}
- {style: wrong_format, label: SLOW, text: "Answer: B) Slow down"}
- {style: wrong_format, label: LEFT, text: "Meta-action: <LEFT>"}
- {style: wrong_format, label: SLOW, text: "Meta-action = Slow Down"}
- {style: wrong_format, label: IDLE, text: "meta-action: maintain"}
- {style: wrong_format, label: FAST, text: "ACTION=SPEED_UP"}
- {style: wrong_format, label: IDLE, text: "Output: IDLE"}
- {style: wrong_format, label: IDLE, text: "Meta-action: CRUISE"}
- {style: wrong_format, label: SLOW, text: "Meta-action: YIELD"}
- {style: wrong_format, label: SLOW, text: "The pedestrian may cross, so the ego vehicle should slow down.\nMeta-action: <SLOW|FAST|LEFT|RIGHT|IDLE>"}
- {style: wrong_format, label: FAST, text: "Meta-action: <SLOW|FAST|LEFT|RIGHT|IDLE>\nThe road is clear; accelerate."}
- {style: wrong_format, label: LEFT, text: "Meta-action: Lane change to the left"}
- {style: wrong_format, label: RIGHT, text: "Meta-action: RIGHT TURN"}
- {style: wrong_format, label: SLOW, text: "meta_action: SLOW_DOWN"}
- {style: wrong_format, label: IDLE, text: "Meta-action: KEEP"}
- {style: wrong_format, label: FAST, text: "Meta-action: SPEED UP"}
- {style: wrong_format, label: SLOW, text: "Meta-action: 'slow'"}
- {style: wrong_format, label: LEFT, text: "The answer is (C) LEFT."}
- {style: wrong_format, label: SLOW, text: "```json\n{\"meta_action\": \"SLOW\", \"reason\": \"pedestrian crossing\"}\n```"}
- {style: wrong_format, label: IDLE, text: "Meta-action: MAINTAIN_SPEED"}
- {style: wrong_format, label: SLOW, text: "ACTION: DECELERATE; REASON: vehicle ahead braking"}
- {style: wrong_format, label: RIGHT, text: "Meta-action: go right"}
- {style: wrong_format, label: LEFT, text: "Meta-action: move left"}

# --- paraphrase: the same decisions in other words (route phrasing, idioms, "proceed quickly") --------
- {style: paraphrase, label: RIGHT, text: "Take the next right."}
- {style: paraphrase, label: LEFT, text: "The route says to take the first left, so the ego vehicle should take the first left after the bridge."}
- {style: paraphrase, label: RIGHT, text: "At the roundabout, take the first exit."}
- {style: paraphrase, label: RIGHT, text: "The ego vehicle should take the next exit to follow the route."}
- {style: paraphrase, label: LEFT, text: "The exit is on the left; take the exit on the left."}
- {style: paraphrase, label: FAST, text: "The road is clear, so proceed quickly."}
- {style: paraphrase, label: FAST, text: "Nothing is in the way; the ego vehicle can proceed at a higher pace."}
- {style: paraphrase, label: FAST, text: "Pick up the pace, the lane ahead is empty."}
- {style: paraphrase, label: LEFT, text: "Hang a left at the junction."}
- {style: paraphrase, label: LEFT, text: "Bear left at the fork."}
- {style: paraphrase, label: RIGHT, text: "Keep right to let the faster car pass."}
- {style: paraphrase, label: LEFT, text: "Get over into the left lane before the junction."}
- {style: paraphrase, label: FAST, text: "Go a bit faster; we are holding up traffic."}
- {style: paraphrase, label: LEFT, text: "Pass the truck on the left."}
- {style: paraphrase, label: SLOW, text: "Let off the gas, the light ahead is turning amber."}
- {style: paraphrase, label: SLOW, text: "Hit the brakes!"}
- {style: paraphrase, label: FAST, text: "Step on it, the light is green."}
- {style: paraphrase, label: IDLE, text: "Carry on as you are."}
- {style: paraphrase, label: IDLE, text: "Stay the course."}
- {style: paraphrase, label: IDLE, text: "Hold steady; nothing requires a reaction."}
- {style: paraphrase, label: RIGHT, text: "Make way for the ambulance by pulling over to the right."}
- {style: paraphrase, label: LEFT, text: "Move over one lane to the left."}
- {style: paraphrase, label: RIGHT, text: "Turn off at the next right."}
- {style: paraphrase, label: LEFT, text: "Take a left here."}
- {style: paraphrase, label: RIGHT, text: "Head right at the junction."}
- {style: paraphrase, label: SLOW, text: "Creep forward until the pedestrian has crossed."}
- {style: paraphrase, label: SLOW, text: "Go at a crawl past the school."}
- {style: paraphrase, label: FAST, text: "Get up to speed with the traffic on the main road."}
- {style: paraphrase, label: FAST, text: "Return to the speed limit now that the junction is clear."}
- {style: paraphrase, label: FAST, text: "Close the gap to the car ahead, it is pulling away."}
- {style: paraphrase, label: SLOW, text: "Ease up a little; the car in front is slowing."}
- {style: paraphrase, label: RIGHT, text: "Hug the right side of the lane to give the cyclist on the left room."}
- {style: paraphrase, label: FAST, text: "Proceed quickly through the intersection before the light changes."}
- {style: paraphrase, label: SLOW, text: "Back off from the truck ahead."}
- {style: paraphrase, label: IDLE, text: "Just follow the road as before."}
- {style: paraphrase, label: RIGHT, text: "The route continues right at the next junction; take it."}
- {style: paraphrase, label: FAST, text: "Move along faster; the road is wide open."}

# --- negation_contrast: negated actions, concessions, contrasts, state vs instruction ------------------
- {style: negation_contrast, label: FAST, text: "Although there is a car ahead, it is far, so accelerate."}
- {style: negation_contrast, label: IDLE, text: "Do not accelerate."}
- {style: negation_contrast, label: IDLE, text: "Don't turn left, keep straight."}
- {style: negation_contrast, label: FAST, text: "We're going slowly, so speed up."}
- {style: negation_contrast, label: FAST, text: "The ego vehicle is driving slowly while the road is empty, so it should speed up."}
- {style: negation_contrast, label: SLOW, text: "Even though the light is green, slow down because a pedestrian is still crossing."}
- {style: negation_contrast, label: IDLE, text: "There is no need to brake; the car ahead is accelerating away."}
- {style: negation_contrast, label: SLOW, text: "Instead of changing lanes to the left, slow down behind the truck."}
- {style: negation_contrast, label: RIGHT, text: "Rather than braking, move to the right lane."}
- {style: negation_contrast, label: IDLE, text: "The ego vehicle should not speed up but should keep its current speed."}
- {style: negation_contrast, label: IDLE, text: "Turning right is not possible because of the barrier; keep going straight."}
- {style: negation_contrast, label: IDLE, text: "Although the left lane is free, stay in the current lane."}
- {style: negation_contrast, label: LEFT, text: "The ego vehicle should not brake hard; instead it should change to the left lane."}
- {style: negation_contrast, label: IDLE, text: "Despite the cyclist on the right, there is enough room, so maintain speed."}
- {style: negation_contrast, label: IDLE, text: "Don't slow down, the car behind is close; keep the speed."}
- {style: negation_contrast, label: FAST, text: "The ego vehicle doesn't need to change lanes. It should accelerate to the speed limit."}
- {style: negation_contrast, label: FAST, text: "No need to turn; just go faster."}
- {style: negation_contrast, label: SLOW, text: "The car ahead is fast, but the ego vehicle should still slow down for the crosswalk."}
- {style: negation_contrast, label: IDLE, text: "The ego is not required to slow down or change lanes."}
- {style: negation_contrast, label: SLOW, text: "Do not turn right yet; wait for the pedestrian to cross."}
- {style: negation_contrast, label: IDLE, text: "Never mind the parked cars; they are not moving. Carry on straight."}
- {style: negation_contrast, label: FAST, text: "Though the ego vehicle is slow at the moment, it should accelerate since the lane is clear."}
- {style: negation_contrast, label: SLOW, text: "It is tempting to overtake on the left, but the safe choice is to stay behind and slow down."}
- {style: negation_contrast, label: IDLE, text: "The ego vehicle should avoid changing lanes and continue at the same speed."}
- {style: negation_contrast, label: LEFT, text: "While the right lane looks free, the route turns left, so move to the left lane."}
- {style: negation_contrast, label: IDLE, text: "Accelerating is unnecessary; keep the current pace."}
- {style: negation_contrast, label: FAST, text: "We are slow compared with the traffic around us; let's speed up."}
- {style: negation_contrast, label: IDLE, text: "Do not change lanes."}
- {style: negation_contrast, label: SLOW, text: "The ego should not accelerate; it should reduce speed because the light is amber."}
- {style: negation_contrast, label: RIGHT, text: "There is no point in slowing down for the cyclist behind us; instead, shift right to let it pass."}
- {style: negation_contrast, label: IDLE, text: "No braking or steering is needed at this moment."}
- {style: negation_contrast, label: FAST, text: "The ego vehicle is currently going slowly. Because nothing is ahead, it should speed up."}
- {style: negation_contrast, label: SLOW, text: "Even if the road looks clear, the ego vehicle must slow down near the school zone."}
- {style: negation_contrast, label: IDLE, text: "Do not stop here, the junction is clear; continue driving."}

# --- disagreement: the prose and the Meta-action line disagree; the explicit line wins ----------------
- {style: disagreement, label: LEFT, text: "The ego vehicle should slow down for the pedestrian.\nMeta-action: LEFT"}
- {style: disagreement, label: SLOW, text: "The road ahead is clear and the ego vehicle could accelerate, but the pedestrian on the right might step out.\nMeta-action: SLOW"}
- {style: disagreement, label: FAST, text: "I would suggest keeping the current speed.\nMeta-action: FAST"}
- {style: disagreement, label: IDLE, text: "Turn right at the junction.\nMeta-action: IDLE"}
- {style: disagreement, label: SLOW, text: "Meta-action: SLOW\nReason: the pedestrian may cross; an alternative would be to change to the left lane."}
- {style: disagreement, label: RIGHT, text: "Accelerate to pass the truck.\n\n**Meta-action:** **Right**"}
- {style: disagreement, label: FAST, text: "The ego vehicle should brake.\nmeta-action: fast"}
- {style: disagreement, label: SLOW, text: "Meta-action: FAST\nWait - the light just turned red, the ego vehicle must stop.\nMeta-action: SLOW"}
- {style: disagreement, label: LEFT, text: "Keep going straight and maintain speed.\nMeta-action: left"}
- {style: disagreement, label: IDLE, text: "The car on the left is turning right in front of us. The ego should brake hard.\nMeta-action: IDLE"}
- {style: disagreement, label: RIGHT, text: "Slow down, then turn left at the junction.\nMeta-action: RIGHT"}
- {style: disagreement, label: SLOW, text: "Change lanes to the right to overtake.\nMETA-ACTION: SLOW"}
- {style: disagreement, label: FAST, text: "**Planning:** slow down and yield.\n**Meta-action:** FAST"}
- {style: disagreement, label: LEFT, text: "{\"reasoning\": \"the ego should keep its lane\", \"meta_action\": \"LEFT\"}"}
- {style: disagreement, label: IDLE, text: "Steer left to avoid the obstacle. Meta-action: IDLE"}
- {style: disagreement, label: SLOW, text: "Although speeding up would clear the junction sooner, Meta-action: SLOW"}
- {style: disagreement, label: RIGHT, text: "The ego vehicle is driving slowly.\nMeta-action: RIGHT"}
- {style: disagreement, label: FAST, text: "Do not accelerate near the school.\nMeta-action: FAST"}
- {style: disagreement, label: IDLE, text: "Take the next right.\nMeta-action: Idle"}
- {style: disagreement, label: LEFT, text: "Proceed quickly through the junction.\nMeta-action: `LEFT`"}

# --- verbose (continued) ------------------------------------------------------------------------------
- style: verbose
  label: SLOW
  text: |-
    **Identification.** The critical object is a dark SUV in the front view, 9 m ahead, in our lane.
    **Prediction.** Its brake lights are on and it is slowing down to turn right into a parking lot; it will block our lane for 2-3 s. The car on the left is overtaking us.
    **Planning.** We cannot go left because of the overtaking car, and turning right is not on our route. The ego vehicle should reduce its speed and follow the SUV at a safe distance until it has turned.

    Meta-action: SLOW
- style: verbose
  label: FAST
  text: |-
    **Identification.** Nothing critical: the front-left view shows a parked bus, the other views are empty.
    **Prediction.** The parked bus has its doors closed and no indicator on; it will stay parked.
    **Planning.** The ego is at 14 km/h in a 40 km/h zone with a free lane, so it should accelerate smoothly to the speed limit.

    Meta-action: FAST
- style: verbose
  label: IDLE
  text: |-
    The car in front is slowing down slightly but is still 30 m away; the pedestrian on the right is walking along the sidewalk; a car in the rear-left view is turning left. None of them will reach our lane in the next few seconds.

    The ego vehicle is already at a comfortable speed for this street. It should keep the current state, neither braking nor accelerating.
- style: verbose
  label: LEFT
  text: |-
    Scene overview: two lanes in our direction. In the front view, a broken-down car with hazard lights stands in our lane 25 m ahead. In the rear-left view, the nearest car in the left lane is about 40 m behind and not closing fast. The right shoulder is narrow and has a pedestrian walking on it.

    The ego vehicle should signal and move to the left lane now, while the gap behind is large, then pass the broken-down car.

    Meta-action: LEFT
- style: verbose
  label: RIGHT
  text: |-
    Identification: a motorcyclist in the rear-left view, moving fast and weaving between lanes; the right lane is free in the front-right and rear-right views; ahead, the road is clear.
    Prediction: the motorcyclist will pass us on the left within a few seconds and may cut in close.
    Planning: to give the motorcyclist room and avoid a side collision, the ego vehicle should change lanes to the right.
- style: verbose
  label: SLOW
  text: |-
    Ok, so we have a crosswalk in the front view about 20 m ahead with no pedestrians on it, but there is a pedestrian in the front-left view walking toward it quickly, and a dog off the lead on the right sidewalk. The vehicle behind us in the rear view is at a normal distance.

    The pedestrian will probably reach the crosswalk at the same time as us and the dog could run into the road. We should slow down now so that we can stop before the crosswalk if needed.
- style: verbose
  label: IDLE
  text: |-
    ## Identification
    A truck in the front-right view, parked with its ramp down; a worker carries boxes on the sidewalk behind it.

    ## Prediction
    The truck stays parked; the worker stays on the sidewalk, away from our lane.

    ## Planning
    There is enough room to pass the truck without leaving our lane. The ego vehicle should continue at its current speed in its lane.

    Meta-action: IDLE
- style: verbose
  label: FAST
  text: |-
    The merge lane we are in joins the main road in 80 m. Traffic on the main road, visible in the front-left and rear-left views, is moving at about 60 km/h while we are at 30 km/h. There is a gap behind a blue van in the rear-left view.

    To merge safely into that gap we need to match the speed of the main road first, so the ego vehicle should accelerate along the merge lane now.
