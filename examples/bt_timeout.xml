<?xml version="1.0"?>
<!-- A hand-written BehaviorTree.CPP v4 tree of learned mining skills (examples/bt_skill.py ticks it):
     the necklace skill runs under a 100 ms Timeout, which halts it from BT.CPP's timer thread. -->
<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <Sequence>
      <Fallback><stone_pickaxe_to_1/><AlwaysFailure/></Fallback>
      <RetryUntilSuccessful num_attempts="3"><iron_to_1/></RetryUntilSuccessful>
      <SubTree ID="Jewel"/>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="Jewel">
    <ReactiveSequence>
      <AlwaysSuccess/>
      <Timeout msec="100"><necklace_to_1/></Timeout>
    </ReactiveSequence>
  </BehaviorTree>
</root>
