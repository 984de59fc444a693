"""One package per system; each wires models, controllers, estimators and adaptation into a closed loop."""
