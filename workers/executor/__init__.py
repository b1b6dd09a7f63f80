"""Affordance-based behaviours (ch. 3): perceptual proxy x control law x behaviour primitive.

Pure modules so far: `controllers` (the registered control laws, one file each), `dynamics` (the models MPC plans
with), `mpc` (the OSQP model-predictive controller and the plan-once baseline), `monitoring` (the abort and success
rules of ch. 3.2.4).
"""
