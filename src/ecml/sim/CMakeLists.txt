ecml_module(sim DEPS ecml_core ecml_io ecml_geo ecml_bev GDAL::GDAL)
