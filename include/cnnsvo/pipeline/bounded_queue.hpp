#pragma once
// A bounded multi-producer multi-consumer queue with an explicit policy when it is full:
//   Block       push waits until a consumer makes room (back-pressure: the producer slows
//               down to the consumer's pace; used where no item may be lost),
//   DropOldest  push removes the oldest waiting item to make room and counts it (used where
//               the newest item matters most, e.g. depth requests when the network is behind).
// close() wakes everyone: pushes after it are refused, pops drain what is left and then return
// nothing. All operations are thread-safe.
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <mutex>
#include <optional>
#include <stdexcept>

namespace cnnsvo::pipeline {

enum class FullPolicy { Block, DropOldest };
enum class PushResult { Pushed, PushedDroppingOldest, Closed };

template <typename T>
class BoundedQueue {
 public:
  BoundedQueue(std::size_t capacity, FullPolicy policy) : capacity_(capacity), policy_(policy) {
    if (capacity == 0) throw std::invalid_argument("BoundedQueue: capacity 0");
  }
  BoundedQueue(const BoundedQueue&) = delete;
  BoundedQueue& operator=(const BoundedQueue&) = delete;

  // `dropped` (DropOldest only, may be null) receives the item that made room, so the caller can
  // still account for it.
  PushResult push(T item, std::optional<T>* dropped = nullptr) {
    std::unique_lock<std::mutex> lock(mutex_);
    if (policy_ == FullPolicy::Block)
      not_full_.wait(lock, [&] { return closed_ || items_.size() < capacity_; });
    if (closed_) return PushResult::Closed;
    PushResult result = PushResult::Pushed;
    if (items_.size() >= capacity_) {  // DropOldest
      if (dropped) *dropped = std::move(items_.front());
      items_.pop_front();
      ++dropped_;
      result = PushResult::PushedDroppingOldest;
    }
    items_.push_back(std::move(item));
    lock.unlock();
    not_empty_.notify_one();
    return result;
  }

  // Waits for an item; empty once the queue is closed and drained.
  std::optional<T> pop() {
    std::unique_lock<std::mutex> lock(mutex_);
    not_empty_.wait(lock, [&] { return closed_ || !items_.empty(); });
    return takeLocked(lock);
  }
  std::optional<T> tryPop() {
    std::unique_lock<std::mutex> lock(mutex_);
    return takeLocked(lock);
  }

  // Everything waiting, oldest first, counted as dropped (a consumer that will not get to it).
  std::deque<T> takeAll() {
    std::deque<T> taken;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      taken.swap(items_);
      dropped_ += taken.size();
    }
    not_full_.notify_all();
    return taken;
  }

  void close() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      closed_ = true;
    }
    not_empty_.notify_all();
    not_full_.notify_all();
  }

  bool closed() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return closed_;
  }
  std::size_t size() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return items_.size();
  }
  std::size_t dropped() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return dropped_;
  }
  std::size_t capacity() const { return capacity_; }
  FullPolicy policy() const { return policy_; }

 private:
  std::optional<T> takeLocked(std::unique_lock<std::mutex>& lock) {
    if (items_.empty()) return std::nullopt;
    T item = std::move(items_.front());
    items_.pop_front();
    lock.unlock();
    not_full_.notify_one();
    return item;
  }

  const std::size_t capacity_;
  const FullPolicy policy_;
  mutable std::mutex mutex_;
  std::condition_variable not_empty_, not_full_;
  std::deque<T> items_;
  std::size_t dropped_ = 0;
  bool closed_ = false;
};

}  // namespace cnnsvo::pipeline
