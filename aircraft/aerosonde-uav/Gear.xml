<?xml version="1.0"?>
<!-- Flown in the air only; the harness detects ground strikes itself (JSBSim has no crash logic). -->
<ground_reactions/>
