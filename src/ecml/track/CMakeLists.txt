ecml_module(track DEPS ecml_core ecml_io ecml_geo ecml_search ecml_localize ecml_torch nlohmann_json::nlohmann_json)
