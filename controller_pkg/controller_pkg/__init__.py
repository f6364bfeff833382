"""Closed-loop QP controller with adaptive-gain constraints (Djeha, Tanguy, Kheddar 2020).

The library (everything in this package except ``controller_pkg.ros``) has no ROS import: it is
plain Python over Pinocchio, python-fcl and ProxSuite, tested on its own. The nodes live in
``controller_pkg.ros`` and are thin: parameters in, messages to numpy, one ``step()``, numpy back
to messages.
"""
