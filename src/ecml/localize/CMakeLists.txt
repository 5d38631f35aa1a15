ecml_module(localize DEPS ecml_core ecml_geo ecml_bev ecml_model ecml_search ecml_torch)
