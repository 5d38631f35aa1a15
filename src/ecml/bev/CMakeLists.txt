ecml_module(bev DEPS ecml_core)
