ecml_module(geo DEPS ecml_core GDAL::GDAL)
