ecml_module(core DEPS Threads::Threads)
