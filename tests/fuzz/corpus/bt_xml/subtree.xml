<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <Sequence name="s">
      <SubTree ID="Sub" target="{goal}" limit="3"/>
      <Repeat num_cycles="2"><AlwaysSuccess/></Repeat>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="Sub">
    <Fallback><Condition ID="EpisodeDone"/><Action ID="GiveUp" name="g"/></Fallback>
  </BehaviorTree>
</root>
