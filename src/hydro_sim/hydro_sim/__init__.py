"""hydro_sim — the simulated machine (no rclpy outside the nodes): the read-only machine model
(:mod:`hydro_sim.model`, what controllers get), the plants built on it (:mod:`hydro_sim.plant`: model +
state + integrator), the actuator physics, mismatch and sensors, the RGB-D camera; nodes plant_node and
camera_node."""
