ecml_module(model DEPS ecml_core ecml_bev ecml_torch nlohmann_json::nlohmann_json)
