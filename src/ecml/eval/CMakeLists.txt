ecml_module(eval DEPS ecml_core ecml_io ecml_geo ecml_bev ecml_model ecml_search ecml_localize ecml_train ecml_report ecml_torch
            nlohmann_json::nlohmann_json)
