<root main_tree_to_execute="MainTree">
  <BehaviorTree ID="MainTree">
    <RecoveryNode number_of_retries="6" name="NavigateRecovery">
      <PipelineSequence name="NavigateWithReplanning">
        <RateController hz="1.0">
          <ComputePathToPose goal="{goal}" path="{path}" planner_id="GridBased"/>
        </RateController>
        <SequenceStar>
          <RetryUntilSuccesful num_attempts="2"><SubTreePlus ID="Follow" __autoremap="true"/></RetryUntilSuccesful>
          <SubTree ID="Follow" path="path" __shared_blackboard="true"/>
        </SequenceStar>
      </PipelineSequence>
      <ReactiveFallback name="RecoveryFallback">
        <GoalUpdated/>
        <RoundRobin name="RecoveryActions">
          <Spin spin_dist="1.57"/>
          <Wait wait_duration="5"/>
        </RoundRobin>
      </ReactiveFallback>
    </RecoveryNode>
  </BehaviorTree>
  <BehaviorTree ID="Follow">
    <FollowPath path="{path}" controller_id="FollowPath"/>
  </BehaviorTree>
</root>
