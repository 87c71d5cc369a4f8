// The event bus behind GET /v1/events: publishers never wait, slow readers lose their oldest events (and
// are told how many), the number of readers is capped, and closing wakes every reader.
#include "server/events.h"

#include <gtest/gtest.h>

#include <chrono>
#include <thread>

namespace server {
namespace {

using std::chrono::milliseconds;

TEST(SseBlockTest, EachLineOfTheDataIsADataField) {
  EXPECT_EQ(SseBlock("job", "{\"id\":\"1\"}"), "event: job\ndata: {\"id\":\"1\"}\n\n");
  EXPECT_EQ(SseBlock("x", "a\nb"), "event: x\ndata: a\ndata: b\n\n");
}

TEST(EventBusTest, EveryReaderGetsEveryEventInOrder) {
  auto bus = EventBus::Create(4, 16);
  EXPECT_FALSE(bus->HasSubscribers());
  auto a = bus->Subscribe();
  auto b = bus->Subscribe();
  ASSERT_TRUE(a && b);
  EXPECT_TRUE(bus->HasSubscribers());
  bus->Publish("job", "1");
  bus->Publish("generation", "2");
  for (auto* reader : {a.get(), b.get()}) {
    const std::vector<std::string> blocks = reader->Wait(milliseconds(0));
    ASSERT_EQ(blocks.size(), 2u);
    EXPECT_EQ(blocks[0], SseBlock("job", "1"));
    EXPECT_EQ(blocks[1], SseBlock("generation", "2"));
    EXPECT_TRUE(reader->Wait(milliseconds(0)).empty());
  }
}

TEST(EventBusTest, ASlowReaderLosesItsOldestEventsAndIsToldHowMany) {
  auto bus = EventBus::Create(4, 3);
  auto reader = bus->Subscribe();
  for (int i = 0; i < 10; ++i) bus->Publish("job", std::to_string(i));  // returns at once: nobody reads
  const std::vector<std::string> blocks = reader->Wait(milliseconds(0));
  ASSERT_EQ(blocks.size(), 3u);
  EXPECT_EQ(blocks[0], SseBlock("job", "7"));
  EXPECT_EQ(blocks[2], SseBlock("job", "9"));
  EXPECT_EQ(reader->dropped(), 7u);
}

TEST(EventBusTest, ReadersAreCappedAndALeavingOneFreesItsPlace) {
  auto bus = EventBus::Create(2, 8);
  auto a = bus->Subscribe();
  auto b = bus->Subscribe();
  EXPECT_EQ(bus->Subscribe(), nullptr);
  a.reset();
  EXPECT_NE(bus->Subscribe(), nullptr);
}

TEST(EventBusTest, WaitWakesOnPublishAndOnClose) {
  auto bus = EventBus::Create(2, 8);
  auto reader = bus->Subscribe();
  std::thread publisher([&] {
    std::this_thread::sleep_for(milliseconds(50));
    bus->Publish("job", "late");
  });
  const auto start = std::chrono::steady_clock::now();
  const std::vector<std::string> blocks = reader->Wait(milliseconds(5000));
  publisher.join();
  ASSERT_EQ(blocks.size(), 1u);
  EXPECT_LT(std::chrono::steady_clock::now() - start, milliseconds(4000));

  std::thread closer([&] {
    std::this_thread::sleep_for(milliseconds(50));
    bus->Close();
  });
  EXPECT_TRUE(reader->Wait(milliseconds(5000)).empty());
  closer.join();
  EXPECT_TRUE(reader->closed());
  EXPECT_EQ(bus->Subscribe(), nullptr);  // closed: no new readers
}

}  // namespace
}  // namespace server
