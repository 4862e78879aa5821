# Held-out plan texts: written after the parser's rules were tuned on plan_corpus.yaml and never used to tune
# them; benchmarks/parser_corpus.py reports them separately, as the honest estimate for unseen phrasing.
# Same labelling conventions as plan_corpus.yaml.
- {style: internvl, label: SLOW, text: "A motorcycle in the front-left view is cutting across the lane. The ego vehicle had better lower its speed.\nMeta-action: SLOW"}
- {style: internvl, label: RIGHT, text: "Because the left lane is closing for roadworks, the ego vehicle should move across into the right-hand lane."}
- {style: internvl, label: FAST, text: "No obstacles are present and the ego vehicle is slower than the flow, so it should pick up its pace."}
- {style: internvl, label: IDLE, text: "The ego vehicle can proceed along its lane as it is; nothing in view interferes."}
- {style: internvl, label: LEFT, text: "The ego vehicle should swing out to the left to go around the stopped garbage truck."}
- {style: internvl, label: SLOW, text: "The ego vehicle ought to decelerate, since the vehicle ahead has its hazard lights on."}
- {style: internvl, label: RIGHT, text: "The ego vehicle should prepare to exit right at the upcoming off-ramp."}
- {style: internvl, label: IDLE, text: "Given the situation, the ego vehicle should keep doing what it is doing.\nMeta-action: IDLE"}
- {style: qwen, label: SLOW, text: "The ego vehicle needs to reduce its velocity because a school bus has stopped ahead with its stop sign extended."}
- {style: qwen, label: FAST, text: "### Planning\nThe ego vehicle should gradually raise its speed to the posted limit.\n\n### Meta-action\nFAST"}
- {style: qwen, label: LEFT, text: "**Planning:** Shift into the left lane to overtake the slow-moving tractor."}
- {style: qwen, label: IDLE, text: "The ego vehicle should carry on at a steady pace."}
- {style: qwen, label: RIGHT, text: "The ego car should veer right to keep clear of the cyclist drifting toward the centre line."}
- {style: qwen, label: SLOW, text: "The ego car must stop: the barrier at the railway crossing is coming down."}
- {style: qwen, label: FAST, text: "The vehicle behind is tailgating and the lane ahead is open, so the ego car should go quicker."}
- {style: qwen, label: IDLE, text: "Meta-action: idle\n\nNo pedestrians or vehicles affect the current path."}
- {style: llava, label: SLOW, text: "The driver should take it easy and be prepared to stop, since a dog is running along the sidewalk."}
- {style: llava, label: RIGHT, text: "The driver needs to turn right to follow the road to the destination."}
- {style: llava, label: FAST, text: "The car can go faster because the highway is clear."}
- {style: llava, label: LEFT, text: "The car should change to the left lane because a bus is stopped in the right lane."}
- {style: llava, label: IDLE, text: "The car should just keep driving along the street, as it is empty."}
- {style: llava, label: SLOW, text: "Since there are many people near the road, the car should go slowly."}
- {style: llava, label: SLOW, text: "The driver must be careful and stop at the red light."}
- {style: llava, label: RIGHT, text: "The driver should pull to the right side of the road to let the fire truck pass."}
- {style: gpt, label: SLOW, text: "**Decision:** Back off and widen the gap - the lead car is braking erratically."}
- {style: gpt, label: FAST, text: "Recommendation: build up speed steadily; the on-ramp is long and the main lane is free.\n\nMeta-action: FAST"}
- {style: gpt, label: LEFT, text: "- Check the rear-left view\n- Signal\n- Move one lane left to avoid the stalled car\n\nMeta-action: LEFT"}
- {style: gpt, label: RIGHT, text: "Plan: take the right fork at the split, which the route requires."}
- {style: gpt, label: IDLE, text: "Hold the current lane and speed; no intervention is required."}
- {style: gpt, label: SLOW, text: "The prudent move is to brake lightly until the jaywalker has cleared our lane."}
- {style: gpt, label: FAST, text: "We're under the limit with a clear road ahead, so I'd gently accelerate."}
- {style: gpt, label: LEFT, text: "**Action:** LANE_CHANGE_LEFT\n**Reason:** our lane is blocked by a disabled vehicle."}
- {style: drivelm, label: SLOW, text: "The action is to brake. The reason is that <c1,CAM_FRONT,640.3,480.9> is stopping, and the probability is high."}
- {style: drivelm, label: RIGHT, text: "The action is to turn right. The reason is the route, and the probability is medium."}
- {style: drivelm, label: IDLE, text: "The ego vehicle is going straight. The ego vehicle is driving at a constant speed."}
- {style: drivelm, label: LEFT, text: "Change to the left lane to avoid <c2,CAM_FRONT,700.0,520.0>."}
- {style: drivelm, label: SLOW, text: "Decelerate and wait for <c3,CAM_FRONT_LEFT,200.0,510.0> to pass."}
- {style: drivelm, label: FAST, text: "Speed up to overtake <c1,CAM_FRONT,600.0,500.0>."}
- {style: terse, label: SLOW, text: "Brake now."}
- {style: terse, label: FAST, text: "Gas it."}
- {style: terse, label: LEFT, text: "Left lane."}
- {style: terse, label: RIGHT, text: "Go right."}
- {style: terse, label: IDLE, text: "Steady."}
- {style: terse, label: SLOW, text: "slower"}
- {style: terse, label: FAST, text: "Quicker."}
- {style: terse, label: IDLE, text: "Straight on."}
- style: verbose
  label: SLOW
  text: |-
    The front view shows a line of cars at the junction ahead; the last one is about 15 m away and stationary. In the front-right view a pedestrian is waiting to cross. The left lane is also queued. The rear view shows a van following us.

    The queue is not moving, so we will reach the last car soon. The ego vehicle should start braking now to come to a smooth stop behind the queue.
- style: verbose
  label: LEFT
  text: |-
    Identification: a cyclist in the front view, riding in our lane at 15 km/h.
    Prediction: the cyclist will keep riding straight in the lane; the opposite lane is empty as far as the front-left view shows.
    Planning: there is room, so the ego vehicle can pass the cyclist on the left, leaving a wide berth.
- style: verbose
  label: IDLE
  text: |-
    Several pedestrians are on the sidewalk on the right, walking in our direction; a parked truck is on the left; a car in the rear view is far behind. No one is near the kerb and no vehicle is entering the road.

    Nothing requires a change of speed or lane. The ego vehicle should proceed as it is.
- style: verbose
  label: FAST
  text: |-
    The junction we were waiting at is now clear: the crossing car in the front-left view has left and the pedestrian in the front-right view has reached the sidewalk. The light is green. We are stopped.

    The ego vehicle should now pull away and accelerate to normal speed.
- style: verbose
  label: RIGHT
  text: |-
    The route hint says to turn right at the next junction in 20 m. The front-right view shows the side street is empty and nobody is on the crosswalk. A car in the front-left view is waiting to turn left.

    The ego vehicle should go ahead with the right turn.
- style: wrong_format
  label: SLOW
  text: "Meta-action: SLOW_DOWN_AND_STOP"
- {style: wrong_format, label: FAST, text: "{\"decision\": \"accelerate\"}"}
- {style: wrong_format, label: LEFT, text: "Meta-action: L (lane change left)"}
- {style: wrong_format, label: IDLE, text: "Meta-action: NONE (keep going)"}
- {style: wrong_format, label: RIGHT, text: "<action>right</action>"}
- {style: wrong_format, label: SLOW, text: "Answer: (A) decelerate"}
- {style: wrong_format, label: IDLE, text: "Meta-action: STRAIGHT"}
- {style: paraphrase, label: RIGHT, text: "Hang a right after the petrol station."}
- {style: paraphrase, label: LEFT, text: "Take the second left."}
- {style: paraphrase, label: RIGHT, text: "Leave the roundabout at the first exit."}
- {style: paraphrase, label: FAST, text: "Get a move on, we're blocking the junction."}
- {style: paraphrase, label: SLOW, text: "Take your foot off the accelerator and coast to a stop."}
- {style: paraphrase, label: FAST, text: "Floor it, the merge gap is closing."}
- {style: paraphrase, label: IDLE, text: "Stick with the current lane and pace."}
- {style: paraphrase, label: LEFT, text: "Slide over into the left lane."}
- {style: paraphrase, label: SLOW, text: "Drop back a bit behind the lorry."}
- {style: paraphrase, label: FAST, text: "Drive on briskly; nothing is coming."}
- {style: negation_contrast, label: IDLE, text: "Don't brake and don't steer; the cyclist is on the sidewalk."}
- {style: negation_contrast, label: FAST, text: "Although the crosswalk is near, nobody is waiting, so the ego vehicle can speed up."}
- {style: negation_contrast, label: SLOW, text: "Even though the road looks empty, the ego vehicle should slow down for the blind corner."}
- {style: negation_contrast, label: IDLE, text: "There is no reason to change lanes or accelerate."}
- {style: negation_contrast, label: RIGHT, text: "Rather than stopping, the ego vehicle should steer right around the debris."}
- {style: negation_contrast, label: FAST, text: "We're crawling along at 8 km/h with an empty lane, so we should accelerate."}
- {style: negation_contrast, label: IDLE, text: "Do not overtake."}
- {style: negation_contrast, label: SLOW, text: "Do not turn left yet; yield to the oncoming car first."}
- {style: disagreement, label: SLOW, text: "Turn left at the junction.\nMeta-action: SLOW"}
- {style: disagreement, label: IDLE, text: "Speed up a bit.\n**Meta-action:** IDLE"}
- {style: disagreement, label: RIGHT, text: "Meta-action: LEFT\nCorrection: the left lane is taken. Meta-action: RIGHT"}
- {style: disagreement, label: FAST, text: "The ego vehicle should maintain speed.\nMeta-action: Fast"}
