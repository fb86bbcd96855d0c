add_executable(cnnsvo-eval cnnsvo_eval.cpp)
target_link_libraries(cnnsvo-eval PRIVATE cnnsvo_eval CLI11::CLI11)

add_executable(cnnsvo cnnsvo_main.cpp)
target_link_libraries(cnnsvo PRIVATE cnnsvo_eval cnnsvo_synth cnnsvo_io CLI11::CLI11)
