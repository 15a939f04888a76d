"""Robot description (config), its Pinocchio model and its posture envelope."""
