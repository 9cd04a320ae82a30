"""The MMPA model without ROS: parameters, plant, controller, frequency responses, mass
feedforward and the closed-loop trial simulator."""
