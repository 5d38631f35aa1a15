ecml_module(train DEPS ecml_core ecml_io ecml_geo ecml_bev ecml_model ecml_search ecml_torch yaml-cpp nlohmann_json::nlohmann_json)
