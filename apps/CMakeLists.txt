add_executable(cnnsvo-eval cnnsvo_eval.cpp)
target_link_libraries(cnnsvo-eval PRIVATE cnnsvo_eval CLI11::CLI11)

add_executable(cnnsvo cnnsvo_main.cpp)
target_link_libraries(cnnsvo PRIVATE cnnsvo_eval cnnsvo_synth cnnsvo_depth cnnsvo_io CLI11::CLI11)

add_executable(cnnsvo-synth cnnsvo_synth.cpp)
target_link_libraries(cnnsvo-synth PRIVATE cnnsvo_synth CLI11::CLI11)
