ecml_module(report DEPS ecml_core ${OpenCV_LIBS})
