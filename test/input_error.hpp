#pragma once
// The message of a statement that must throw cnnsvo::InputError: the tests of bad input check
// that it names the file, the field and what was expected.
#include <gtest/gtest.h>

#include <functional>
#include <string>

#include "cnnsvo/error.hpp"

namespace cnnsvo::test {

// Runs f, which must throw InputError; returns what() (a failure is recorded otherwise).
inline std::string inputErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected cnnsvo::InputError, got another exception: " << e.what();
    return {};
  } catch (...) {
    ADD_FAILURE() << "expected cnnsvo::InputError, got a non-std exception";
    return {};
  }
  ADD_FAILURE() << "expected cnnsvo::InputError, nothing was thrown";
  return {};
}

}  // namespace cnnsvo::test
