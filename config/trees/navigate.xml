<?xml version="1.0"?>
<!-- aonav's navigation tree (BehaviorTree.CPP v4 dialect). One pass of "decision" is one
     AO-Planner high-level decision: update the map, propose (low-level calls, validation, repair,
     PathAgent), then stop or follow the chosen path, every action proven by the execution guard on
     the latest map first (FollowPath fails where it stops the path; a provisional path the robot advanced along, safety.provisional, ends there with success). UpdateMap starts the map update and succeeds at once; the update runs while Propose's
     low-level model calls are in flight, and Propose waits for it before validating (every other
     node waits for it before it runs), so the map costs no wall time next to a real model. Recoveries: no safe candidate, a guarded stop or collided move, or no progress -> turn and
     re-observe (a turn to look costs no path length); LLM failure -> retry, then the offline fallback proposer. At the decision cap, or
     when the recoveries are exhausted, the robot gives up safely: STOP where it is. -->
<root BTCPP_format="4" main_tree_to_execute="Navigate">
  <BehaviorTree ID="Navigate">
    <ReactiveFallback name="navigate">
      <EpisodeDone name="episode_done"/>
      <Sequence name="decision_cap">
        <DecisionLimitReached name="decision_limit_reached"/>
        <GiveUp name="stop_at_decision_cap"/>
      </Sequence>
      <Fallback name="decide_or_give_up">
        <RecoveryNode name="decide_and_act" number_of_retries="4">
          <Sequence name="decision">
            <UpdateMap name="update_map"/>
            <Fallback name="propose">
              <RetryUntilSuccessful num_attempts="2">
                <Propose name="propose_llm" provider="primary"/>
              </RetryUntilSuccessful>
              <Propose name="propose_fallback" provider="fallback"/>
            </Fallback>
            <Fallback name="stop_or_follow">
              <Sequence name="stop">
                <StopChosen name="stop_chosen"/>
                <CallStop name="call_stop"/>
              </Sequence>
              <Sequence name="follow">
                <HasSafeCandidate name="has_safe_candidate"/>
                <FollowPath name="follow_path"/>
              </Sequence>
            </Fallback>
            <CheckProgress name="check_progress" window="4" min_distance="0.5"/>
          </Sequence>
          <RoundRobin name="recoveries">
            <TurnAndReobserve name="turn_left_90" degrees="90"/>
            <TurnAndReobserve name="turn_around" degrees="180"/>
          </RoundRobin>
        </RecoveryNode>
        <GiveUp name="give_up"/>
      </Fallback>
    </ReactiveFallback>
  </BehaviorTree>
</root>
