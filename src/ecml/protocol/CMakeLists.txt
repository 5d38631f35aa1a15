ecml_module(protocol DEPS ecml_core ecml_geo ecml_sim ecml_train ecml_eval ecml_localize ecml_track yaml-cpp nlohmann_json::nlohmann_json)
