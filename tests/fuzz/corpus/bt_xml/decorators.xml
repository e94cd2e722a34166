<root BTCPP_format="4">
  <BehaviorTree ID="T">
    <ReactiveSequence>
      <Timeout msec="100"><RateController hz="5"><AlwaysFailure/></RateController></Timeout>
      <RetryUntilSuccessful num_attempts="-1"><Inverter><CheckProgress window="4" min_distance="0.5"/></Inverter></RetryUntilSuccessful>
      <PipelineSequence><ForceSuccess><TurnAndReobserve degrees="90"/></ForceSuccess><KeepRunningUntilFailure><Propose provider="primary"/></KeepRunningUntilFailure></PipelineSequence>
      <SubTree ID="T2" _autoremap="true"/>
    </ReactiveSequence>
  </BehaviorTree>
  <BehaviorTree ID="T2"><RoundRobin><UpdateMap/><FollowPath/><ForceFailure><StopChosen/></ForceFailure></RoundRobin></BehaviorTree>
</root>
