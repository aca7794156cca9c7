# Tests of hal/can/canopen against the reference's golden frames and tables (docs/canopen.md).
torquelab_test(test_canopen
  test_nmt_sync.cpp
  test_sdo.cpp
  test_pdo.cpp
  test_emcy.cpp
  test_cia402.cpp
  test_ati_ft.cpp
  test_bus_budget.cpp
  LIBS torquelab_canopen TIMEOUT 60)
