ecml_module(search DEPS ecml_core ecml_geo)
