"""What every node of the graph shares: names and QoS (:mod:`.ros_graph`),
parameter declaration from specs (:mod:`.node_parameters`) and the node
``main()`` runtime (:mod:`.node_runtime`)."""
