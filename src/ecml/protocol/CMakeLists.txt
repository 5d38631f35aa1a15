ecml_module(protocol DEPS ecml_core ecml_geo ecml_sim ecml_train ecml_eval yaml-cpp nlohmann_json::nlohmann_json)
