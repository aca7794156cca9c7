// Test library without the controller factory: a shared library, but no torquelab plugin.
extern "C" int torquelab_test_not_a_plugin() { return 42; }
