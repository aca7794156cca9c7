torquelab_plugin(nullspace nullspace.cpp LIBS torquelab_model)
