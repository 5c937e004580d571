# Recording (tools/record): the MCAP encodings and files (GoogleTest), and the recorder end to
# end against a real trocard, each file checked by an independent reader (npm @mcap/core,
# installed by the test from js/package-lock.json).
trocar_add_gtest(mcap_records_test SOURCES mcap_records_test.cpp DEPS trocar::mcap TIMEOUT 60)
