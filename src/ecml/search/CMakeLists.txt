ecml_module(search DEPS ecml_core ecml_model ecml_geo ecml_bev ecml_torch)
