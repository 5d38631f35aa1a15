ecml_module(model DEPS ecml_core ecml_bev ecml_torch ${OpenCV_LIBS} nlohmann_json::nlohmann_json)
